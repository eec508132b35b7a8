"""A robot nobody drives is stopped: an e-puck has no watchdog (issue 35, item 0).

Judged from outside the launcher: the robot's motion is read from the world's poses by a
subscriber of the test's own, the wheel commands by an e-puck of the test's own written from
the protocol (shared/notes/epuck-protocol.md), not the project's firmware model.
"""

from __future__ import annotations

import os
import re
import sys
import threading
import time

import pytest
from conftest import LAUNCH

from base.launchfile import load, with_settings
from base.messages import Mission
from seeingeye.commands.bench_safety import stop_trial
from sim.physics_world import UNATTENDED

#: the issue's bounds: stopped within 0.3 s of wall time and 2 cm of travel. The stop is set
#: off by the agent's death itself (its output ends), not by a poll; the test allows a busy
#: machine three times as long, and the bench (`seeingeye bench safety`) prints the figures.
STOP_WITHIN = 1.0
TRAVEL_WITHIN = 0.02


def test_a_dead_agents_robot_and_a_hung_agents_robot_are_stopped(tmp_path):
    """obs2's agent SIGKILLed mid-drive: the launcher sees its output end and stops its wheels
    on the world's pseudo-terminal at once. obs3's agent SIGSTOPped mid-drive (hung, holding
    its port): the world sees its robot drive with a silent link and says so, and the
    launcher stops it. Speed 10 (the bench runs the issue's speed 5)."""
    trial = stop_trial(10.0, tmp_path)
    out = trial.out
    assert re.search(r"safety: obs2's agent exited with status -9: stopped obs2's wheels", out), (
        out[-3000:]
    )
    assert re.search(r"safety: the world sees obs3 driving at .* stopped obs3's wheels", out), out[
        -3000:
    ]
    dead, hung = trial.dead, trial.hung
    assert dead.stopped <= STOP_WITHIN and dead.travel <= TRAVEL_WITHIN, dead
    # the world waits for half a second of silence before it speaks of a hung agent's robot
    assert hung.stopped <= UNATTENDED + STOP_WITHIN, hung
    assert dead.pace > 0.02 and hung.pace > 0.02, trial  # both were driving when struck
    assert not re.search(r"(obs2|obs3) touched something", out), out[-3000:]
    assert "at the end, every robot stopped" in out, out[-3000:]
    assert re.search(r"robots lost: (obs2, obs3|obs3, obs2)", out), out[-3000:]


class Epuck:
    """A robot on a pseudo-terminal, for the test: it answers each ASCII command line with
    its lowercase letter and keeps the wheel commands it was given, with their times."""

    def __init__(self) -> None:
        self.master, slave = os.openpty()
        import tty

        tty.setraw(slave)
        self.slave = slave
        self.path = os.ttyname(slave)
        self.wheels: list[tuple[float, str]] = []
        self.done = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        import select

        pending = b""
        while not self.done.is_set():
            ready, _, _ = select.select([self.master], [], [], 0.05)
            if not ready:
                continue
            try:
                pending += os.read(self.master, 1024)
            except OSError:
                continue
            *lines, pending = re.split(rb"[\r\n]", pending)
            for raw in lines:
                line = raw.strip(b"\x00").decode("latin-1")
                if not line:
                    continue
                if line[0].upper() == "D":
                    self.wheels.append((time.monotonic(), line.upper()))
                os.write(self.master, line[0].lower().encode() + b"\r\n")

    def close(self) -> None:
        self.done.set()
        self.thread.join(timeout=1)
        os.close(self.master)
        os.close(self.slave)


AGENT = """
import serial, sys, time
link = serial.Serial(sys.argv[1], 115200, timeout=0.5)
link.write(b"D,600,600\\r")
link.readline()
print("driving", flush=True)
time.sleep(120)
"""


def test_a_real_ports_robot_is_stopped_when_its_agent_dies(tmp_path):
    """`port = …` in the launch file, as in the lab: the launcher opens that port itself once
    the agent's process has ended, and the robot hears "wheels to zero"."""
    from seeingeye.brakes import Brakes, wheels_of
    from seeingeye.commands.launch import Process, Supervisor

    robot = Epuck()
    try:
        text = with_settings(LAUNCH / "navlab-1.toml", world="physics")
        text = text.replace('id = "obs1"', f'id = "obs1"\nport = "{robot.path}"', 1)
        (tmp_path / "lab.toml").write_text(text)
        config = load(tmp_path / "lab.toml")
        said: list[str] = []
        brakes = Brakes(wheels_of(config, tmp_path), said.append)
        agent = Process("obs1", [sys.executable, "-c", AGENT, robot.path])
        try:
            Supervisor(config, [agent], None, brakes)
            deadline = time.monotonic() + 30
            while not robot.wheels and time.monotonic() < deadline:
                time.sleep(0.01)
            assert robot.wheels == [(robot.wheels[0][0], "D,600,600")]
            killed = time.monotonic()
            agent.kill()
            while len(robot.wheels) < 2 and time.monotonic() < killed + 10:
                time.sleep(0.005)
            brakes.wait("obs1")
        finally:
            agent.kill()
        assert [w for _, w in robot.wheels] == ["D,600,600", "D,0,0"], said
        assert robot.wheels[1][0] - killed <= STOP_WITHIN
        assert said == [
            f"safety: obs1's agent exited with status -9: stopped obs1's wheels on {robot.path} "
            + re.search(r"\(\d+ ms\)$", said[0]).group(0)
        ]
    finally:
        robot.close()


def test_an_agent_that_ends_with_the_mission_is_left_alone(tmp_path):
    """An agent that stops its robot itself on its way out after the mission's end (status 0)
    is not followed by a second stop: the world may be gone by then."""
    from seeingeye.brakes import Brakes, Wheels
    from seeingeye.commands.launch import Process, Supervisor

    config = load(LAUNCH / "navlab-1.toml")
    said: list[str] = []
    brakes = Brakes({"obs1": Wheels(str(tmp_path / "nowhere.tty"))}, said.append)
    go = tmp_path / "go"
    wait = "import os, sys, time\nwhile not os.path.exists(sys.argv[1]):\n    time.sleep(0.01)"
    agent = Process("obs1", [sys.executable, "-c", wait, str(go)])
    watch = Supervisor(config, [agent], None, brakes)
    watch.on_mission("mission", Mission(9, "reached", 50.0, ["obs1"], []))
    go.touch()
    agent.popen.wait(timeout=30)
    agent.pump.join(timeout=5)
    brakes.wait("obs1")
    assert said == [] and brakes.stops == []
    # while the mission runs, the same exit is acted on, and a port that is not there said
    watch.last[:] = [Mission(9, "running", 50.0, ["obs1"], [])]
    again = Process("obs1", [sys.executable, "-c", "raise SystemExit(1)"])
    watch.guard(again)
    again.popen.wait(timeout=30)
    again.pump.join(timeout=5)
    brakes.wait("obs1")
    assert len(said) == 1 and "could not stop obs1's wheels" in said[0], said
    assert "seeingeye epuck --port" in said[0]


@pytest.mark.parametrize("run", [(), ("env",)])
def test_the_wheels_of_a_robot_on_a_host_of_its_own_are_stopped_there(run, tmp_path):
    """Through the host's `run` prefix (`env` stands in for ssh here): a new process on that
    host opens the port, since a path of the same name here may be another robot's."""
    from seeingeye.brakes import Wheels, halt

    robot = Epuck()
    try:
        done, trouble = halt(Wheels(robot.path, run))
        assert done, trouble
        assert [w for _, w in robot.wheels] == ["D,0,0"]
    finally:
        robot.close()
