"""Three computers on this one: network namespaces joined by veth links to a bridge.

lab1 holds the bridge (10.77.0.1); lab2 (10.77.0.2) and lab3 (10.77.0.3) hang off it, each by
a veth pair whose lab end `cut` takes down and `mend` brings back: a host's cable pulled and
plugged in again. The addresses exist only inside the namespaces. Needs root and iproute2
(`available` says whether this machine has them); every namespace is deleted on exit.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess

SUBNET = "10.77.0"


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=10)


def available(name: str = f"se{os.getpid() % 100000}") -> bool:
    """Root, iproute2, and a namespace can be made (a container may forbid it)."""
    if os.geteuid() != 0 or shutil.which("ip") is None:
        return False
    try:
        _ip("netns", "add", f"{name}-probe")
        _ip("netns", "del", f"{name}-probe")
    except (subprocess.CalledProcessError, OSError):
        return False
    return True


class Lab:
    """lab1, lab2, lab3 as namespaces `<name>-h1` …; use it as a context manager."""

    def __init__(self, name: str = f"se{os.getpid() % 100000}") -> None:
        self.name = name
        self.hosts = {h: f"{name}-h{h}" for h in (1, 2, 3)}

    def __enter__(self) -> Lab:
        try:
            for ns in self.hosts.values():
                _ip("netns", "add", ns)
                _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", self.hosts[1], "link", "add", "br0", "type", "bridge")
            _ip("-n", self.hosts[1], "addr", "add", f"{SUBNET}.1/24", "dev", "br0")
            _ip("-n", self.hosts[1], "link", "set", "br0", "up")
            for h in (2, 3):
                a, b = self._veth(h, "a"), self._veth(h, "b")
                _ip("link", "add", a, "type", "veth", "peer", "name", b)
                _ip("link", "set", a, "netns", self.hosts[1])
                _ip("link", "set", b, "netns", self.hosts[h])
                _ip("-n", self.hosts[1], "link", "set", a, "master", "br0")
                _ip("-n", self.hosts[1], "link", "set", a, "up")
                _ip("-n", self.hosts[h], "addr", "add", f"{SUBNET}.{h}/24", "dev", b)
                _ip("-n", self.hosts[h], "link", "set", b, "up")
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *_: object) -> None:
        for ns in self.hosts.values():
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=10)

    def _veth(self, h: int, end: str) -> str:
        return f"{self.name}h{h}{end}"  # at most 15 characters: a Linux interface name

    def run(self, h: int) -> list[str]:
        """The prefix that runs a command on host `h`."""
        return ["ip", "netns", "exec", self.hosts[h]]

    def cut(self, h: int) -> None:
        _ip("-n", self.hosts[h], "link", "set", self._veth(h, "b"), "down")

    def mend(self, h: int) -> None:
        _ip("-n", self.hosts[h], "link", "set", self._veth(h, "b"), "up")

    def placed(self, launch_text: str, hosts: dict[str, int]) -> str:
        """A launch file's text with the three [[host]]s (lab1 runs the world, coordinator and
        recorder) and every robot on the host `hosts` gives it."""

        def host(match: re.Match[str]) -> str:
            return f'{match.group(0)}\nhost = "lab{hosts[match.group(1)]}"'

        text = re.sub(r'^id = "([^"]+)"$', host, launch_text, flags=re.M)
        for h in (1, 2, 3):
            runs = '\nruns = ["world", "coordinator", "recorder"]' if h == 1 else ""
            text += (
                f'\n[[host]]\nname = "lab{h}"\naddress = "{SUBNET}.{h}"\n'
                f'run = ["ip", "netns", "exec", "{self.hosts[h]}"]{runs}\n'
            )
        return text
