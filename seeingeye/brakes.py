"""The launcher's stop for a robot nobody drives: an e-puck has no watchdog, so a robot whose
agent died keeps its last wheel speeds until it touches something.

When an agent's process ends while the mission runs, or the world says its robot drives with
nothing on its link (`Unattended`: a hung agent), the launcher opens that robot's serial port
itself, stops the wheels and closes the port again, before the robot's next owner (an agent
started again in auction mode) takes it. A robot on a host of its own is stopped there,
through the host's `run` prefix (`seeingeye epuck --port PORT stop`): its port is that
host's device, and a path of the same name here may be another robot's.
"""

from __future__ import annotations

import logging
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from agents.link import EpuckLink
from base.launchfile import LaunchConfig

#: wall seconds a stop may take: reopening the port, resending, answering
WITHIN = 1.0
REMOTE_WITHIN = 10.0  # through a host's prefix (ssh): a new process there
REPLY = 0.1  # wall seconds to wait for the robot's answer, before sending again


@dataclass(frozen=True)
class Wheels:
    """Where a robot's wheels are reached: its serial port, and the host prefix to run on."""

    port: str
    run: tuple[str, ...] = ()


def wheels_of(config: LaunchConfig, folder: Path) -> dict[str, Wheels]:
    """Every robot with a serial link: a real e-puck's port, or the world's pseudo-terminal
    for a simulated one (`<run folder>/<id>.tty`) with physics; none on the grid."""
    out = {}
    for robot, port in config.ports(folder).items():
        host = config.host_of(robot)
        out[robot] = Wheels(port, tuple(host.run) if host is not None else ())
    return out


class Brakes:
    """Stops robots, one thread a stop, never two at once for the same robot; `say` tells the
    user what was done (a line each)."""

    def __init__(self, wheels: dict[str, Wheels], say: Callable[[str], None]) -> None:
        self.wheels = wheels
        self.say = say
        self.lock = threading.Lock()
        self.underway: dict[str, threading.Thread] = {}
        self.handled: set[int] = set()  # the deaths already acted on (their processes' ids)
        self.stops: list[tuple[str, str, bool, float]] = []  # robot, why, done, seconds

    def stop(self, robot: str, why: str, death: object | None = None) -> None:
        """Stop `robot`'s wheels in the background (unless a stop of it is under way, or this
        `death`, a process object, was already acted on)."""
        if robot not in self.wheels:
            return  # grid motion: the world moves nobody whose agent is gone
        with self.lock:
            if death is not None:
                if id(death) in self.handled:
                    return
                self.handled.add(id(death))
            running = self.underway.get(robot)
            if running is not None and running.is_alive():
                return
            thread = threading.Thread(target=self._stop, args=(robot, why), daemon=True)
            self.underway[robot] = thread
            thread.start()

    def wait(self, robot: str, timeout: float = REMOTE_WITHIN) -> None:
        """Until the stop under way for `robot` (if any) is over."""
        with self.lock:
            thread = self.underway.get(robot)
        if thread is not None:
            thread.join(timeout)

    def _stop(self, robot: str, why: str) -> None:
        wheels = self.wheels[robot]
        t0 = time.monotonic()
        done, trouble = halt(wheels)
        took = time.monotonic() - t0
        self.stops.append((robot, why, done, took))
        if done:
            ms = f"{took * 1e3:.0f} ms"
            self.say(f"safety: {why}: stopped {robot}'s wheels on {wheels.port} ({ms})")
        else:
            self.say(
                f"safety: {why}: could not stop {robot}'s wheels on {wheels.port} ({trouble}); "
                f"stop it by hand: seeingeye epuck --port {wheels.port} stop"
            )


def halt(wheels: Wheels) -> tuple[bool, str]:
    """Wheels to zero on that port; whether the robot answered, and what went wrong if not."""
    if wheels.run:
        argv = [*wheels.run, sys.executable, "-m", "seeingeye", "epuck", "--port", wheels.port]
        try:
            done = subprocess.run(
                [*argv, "--timeout", str(REPLY * 2), "stop"],
                capture_output=True,
                text=True,
                timeout=REMOTE_WITHIN,
            )
        except (OSError, subprocess.TimeoutExpired) as err:
            return False, str(err)
        return done.returncode == 0, (done.stdout + done.stderr).strip()[-200:]
    logging.getLogger("link").setLevel(logging.ERROR)  # our own line says what failed
    link = EpuckLink(wheels.port, timeout=REPLY, retries=2, backoff=(0.01, 0.1))
    try:
        if link.halt(within=WITHIN):
            return True, ""
        return False, link.last_error or "no answer"
    finally:
        link.close()
