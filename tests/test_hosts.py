"""Several hosts: three network namespaces joined by veth links stand in for three computers.

lab1 runs the world, the coordinator and the recorder (and the launcher); obs1 and obs2 run on
lab2, obs3 and the actor on lab3. Addresses 10.77.0.0/24 exist only inside the namespaces.
Needs root and iproute2; skipped elsewhere."""

import os
import re
import shutil
import subprocess
import sys
import threading
import time

import pytest
from conftest import ROOT

NAME = f"se{os.getpid() % 100000}"


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=10)


def _can_make_namespaces() -> bool:
    if os.geteuid() != 0 or shutil.which("ip") is None:
        return False
    try:
        _ip("netns", "add", f"{NAME}-probe")
        _ip("netns", "del", f"{NAME}-probe")
    except (subprocess.CalledProcessError, OSError):
        return False
    return True


pytestmark = pytest.mark.skipif(
    not _can_make_namespaces(), reason="needs root and iproute2 network namespaces"
)


@pytest.fixture(scope="module")
def lab():
    """lab1 holds a bridge; lab2 and lab3 hang off it by veth pairs."""
    hosts = {h: f"{NAME}-h{h}" for h in (1, 2, 3)}
    try:
        for ns in hosts.values():
            _ip("netns", "add", ns)
            _ip("-n", ns, "link", "set", "lo", "up")
        _ip("-n", hosts[1], "link", "add", "br0", "type", "bridge")
        _ip("-n", hosts[1], "addr", "add", "10.77.0.1/24", "dev", "br0")
        _ip("-n", hosts[1], "link", "set", "br0", "up")
        for h in (2, 3):
            a, b = f"{NAME}h{h}a", f"{NAME}h{h}b"
            _ip("link", "add", a, "type", "veth", "peer", "name", b)
            _ip("link", "set", a, "netns", hosts[1])
            _ip("link", "set", b, "netns", hosts[h])
            _ip("-n", hosts[1], "link", "set", a, "master", "br0")
            _ip("-n", hosts[1], "link", "set", a, "up")
            _ip("-n", hosts[h], "addr", "add", f"10.77.0.{h}/24", "dev", b)
            _ip("-n", hosts[h], "link", "set", b, "up")
        yield hosts
    finally:
        for ns in hosts.values():
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=10)


def launch_file(tmp_path, hosts):
    def host(h: int, runs: str = "") -> str:
        return (
            f'[[host]]\nname = "lab{h}"\naddress = "10.77.0.{h}"\n'
            f'run = ["ip", "netns", "exec", "{hosts[h]}"]\n{runs}\n'
        )

    robots = [
        ("obs1", "observer", "[4, 3]", 2),
        ("obs2", "observer", "[6, 3]", 2),
        ("obs3", "observer", "[8, 3]", 3),
        ("actor", "actor", "[2, 2]", 3),
    ]
    text = (
        f'name = "navlab-hosts"\nmap = "{ROOT / "maps" / "navlab.txt"}"\ngoal = [9, 15]\n'
        'algorithm = "C"\nalpha = 30.0\nactor = "MA"\nmax_steps = 400\nworld = "grid"\n\n'
        + host(1, 'runs = ["world", "coordinator", "recorder"]')
        + host(2)
        + host(3)
        + "".join(
            f'[[robot]]\nid = "{i}"\nrole = "{r}"\nstart = {s}\nhost = "lab{h}"\n\n'
            for i, r, s, h in robots
        )
    )
    path = tmp_path / "hosts.toml"
    path.write_text(text)
    return path


def launcher(hosts, path, *extra):
    return subprocess.Popen(
        [
            "ip",
            "netns",
            "exec",
            hosts[1],
            sys.executable,
            "-m",
            "seeingeye",
            "launch",
            str(path),
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT,
    )


def test_three_hosts_run_the_mission_to_the_goal(lab, tmp_path):
    proc = launcher(
        lab, launch_file(tmp_path, lab), "--speed", "100", "--record", str(tmp_path / "run.mcap")
    )
    out = proc.communicate(timeout=180)[0]
    assert proc.returncode == 0, out[-3000:]
    assert re.search(r"started obs1 pid \d+ on lab2 \(10\.77\.0\.2\)", out)
    assert re.search(r"started actor pid \d+ on lab3 \(10\.77\.0\.3\)", out)
    assert re.search(r"started coordinator pid \d+ on lab1 \(10\.77\.0\.1\)", out)
    assert "mission reached: 85 steps, actor moves (PA) 58" in out  # as on one host
    assert "robots lost: none" in out


def test_a_cut_link_stops_that_hosts_robots_and_the_mission_resumes_when_it_returns(lab, tmp_path):
    """lab2's link goes down for 4 s mid-mission: its robots are lost (their cells held as
    obstacles), the others carry on; when the link returns they rejoin, and the mission
    reaches the goal with nobody lost."""
    proc = launcher(lab, launch_file(tmp_path, lab), "--speed", "30")
    lines, stamps = [], []
    cut = threading.Event()

    def read():
        for line in proc.stdout:
            lines.append(line)
            stamps.append(time.monotonic())
            if line.startswith("step 10:"):
                cut.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert cut.wait(60), "".join(lines)[-2000:]
        link = f"{NAME}h2b"
        down = time.monotonic()
        _ip("-n", lab[2], "link", "set", link, "down")
        time.sleep(4.0)
        _ip("-n", lab[2], "link", "set", link, "up")
        up = time.monotonic()
        proc.wait(timeout=180)
        reader.join(timeout=5)
    finally:
        proc.kill()
    out = "".join(lines)
    assert proc.returncode == 0, out[-3000:]
    assert "Traceback" not in out
    gone = [
        t
        for t, line in zip(stamps, lines, strict=True)
        if re.search(r"obs[12] is gone|obs[12] missed", line)
    ]
    back = [t for t, line in zip(stamps, lines, strict=True) if re.search(r"obs[12] is back", line)]
    assert gone and back, out[-3000:]
    assert not re.search(r"(obs3|actor) (is gone|missed)", out)  # lab3 never noticed
    assert min(gone) > down and max(back) > up
    assert re.search(r"mission reached: .*robots lost: none", out), out[-3000:]
    print(f"lost {min(gone) - down:.1f} s after the cut; back {max(back) - up:.1f} s after")
