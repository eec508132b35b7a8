"""The agent's serial client against the virtual e-puck over a real pseudo-terminal: normal
use, a port that closes mid-run and comes back, garbage on the line, slow and missing replies."""

import os
import select
import threading
import time
from pathlib import Path

import pytest

from agents.link import EpuckLink, LinkError
from sim.ptys import EpuckPort


class Server:
    """Pumps one EpuckPort on a thread; `before_reply` may delay or spoil what it sends."""

    def __init__(self, link: Path | None = None, before_reply=None) -> None:
        self.port = EpuckPort(link)
        self.before_reply = before_reply
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while self.running:
            ready, _, _ = select.select([self.port], [], [], 0.02)
            if not ready:
                continue
            if self.before_reply is None:
                self.port.pump()
                continue
            try:
                data = os.read(self.port.master, 4096)
            except OSError:
                continue
            reply = self.port.epuck.feed(data)
            self.port.write(self.before_reply(reply))

    def stop(self) -> None:
        self.running = False
        self.thread.join(5)
        self.port.close()


@pytest.fixture
def server():
    s = Server()
    yield s
    s.stop()


def test_speed_stop_leds_counters_and_version(server):
    with EpuckLink(server.port.device) as link:
        assert link.connect(time.monotonic() + 2)
        assert link.version().startswith("v,Version")
        link.speed(300, -1200)
        assert (server.port.epuck.left, server.port.epuck.right) == (300, -1000)
        assert link.speeds() == (300, -1000)
        server.port.epuck.counts = [70000, -5]
        assert link.counters() == (70000 - 65536, -5)
        link.led(8, 1)
        link.body_led(1)
        assert server.port.epuck.leds == 0x1FF
        link.stop()
        assert link.speeds() == (0, 0)
        assert server.port.epuck.leds == 0x1FF  # stop keeps the LEDs for the camera
        assert "garbage" not in link.trouble  # the banner was flushed, not taken as a reply


def test_garbage_on_the_line_is_skipped_and_the_link_resynchronises():
    noise = iter([b"\x00\xff#@!\r\nzz\r\n", b"\xde\xad\r\n"] + [b""] * 100)
    s = Server(before_reply=lambda reply: next(noise) + reply)
    try:
        with EpuckLink(s.port.device) as link:
            assert link.connect(time.monotonic() + 2)
            link.speed(100, 100)
            assert link.speeds() == (100, 100)
            assert link.trouble["garbage"] >= 2
    finally:
        s.stop()


def test_slow_replies_within_the_timeout_are_waited_for():
    def slow(reply: bytes) -> bytes:
        time.sleep(0.15)
        return reply

    s = Server(before_reply=slow)
    try:
        with EpuckLink(s.port.device, timeout=0.5) as link:
            assert link.connect(time.monotonic() + 2)
            link.speed(10, 20)
            assert link.speeds() == (10, 20)
            assert link.trouble["timeout"] == 0
    finally:
        s.stop()


def test_a_silent_robot_raises_link_error_after_the_retries():
    s = Server(before_reply=lambda reply: b"")
    try:
        with EpuckLink(s.port.device, timeout=0.05, retries=3) as link:
            assert link.connect(time.monotonic() + 2)
            t0 = time.monotonic()
            with pytest.raises(LinkError, match="after 3 tries"):
                link.speed(1, 1)
            assert time.monotonic() - t0 < 1.0
            assert link.trouble["timeout"] == 3
    finally:
        s.stop()


def test_a_port_that_vanishes_mid_run_is_reopened_when_it_returns(tmp_path):
    path = tmp_path / "obs1.tty"
    s = Server(path)
    link = EpuckLink(str(path), timeout=0.1, retries=2, backoff=(0.02, 0.1))
    try:
        assert link.connect(time.monotonic() + 2)
        link.speed(200, 200)
        s.stop()  # the robot goes away: its device and link are gone
        with pytest.raises(LinkError):
            link.speed(0, 0)
        assert link.trouble["port lost"] >= 1 or link.trouble["timeout"] >= 1
        with pytest.raises(LinkError):  # down: fails at once, no blocking
            link.speed(0, 0)
        s = Server(path)  # a new robot behind the same path
        assert link.connect(time.monotonic() + 3)
        link.speed(50, 60)
        assert (s.port.epuck.left, s.port.epuck.right) == (50, 60)
    finally:
        link.close()
        s.stop()


def test_connect_gives_up_at_its_deadline_when_no_port_appears(tmp_path):
    link = EpuckLink(str(tmp_path / "nothing.tty"), backoff=(0.02, 0.05))
    t0 = time.monotonic()
    assert not link.connect(t0 + 0.3)
    assert 0.2 < time.monotonic() - t0 < 1.0
    assert link.trouble["open failed"] >= 3


def test_the_diagnostic_command_against_a_standalone_virtual_epuck():
    import re
    import signal
    import subprocess
    import sys

    from conftest import ROOT

    served = subprocess.Popen(
        [sys.executable, "-m", "seeingeye", "sim", "epuck"],
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    try:
        device = served.stdout.readline().split()[-1]

        def epuck(*args):
            return subprocess.run(
                [sys.executable, "-m", "seeingeye", "epuck", "--port", device, *args],
                capture_output=True,
                text=True,
                cwd=ROOT,
                timeout=30,
            )

        ping = epuck("ping")
        assert ping.returncode == 0 and "virtual e-puck" in ping.stdout, ping.stderr
        drive = epuck("drive", "--left", "500", "--right", "-500", "--seconds", "0.4")
        moved = re.search(r"made (-?\d+), (-?\d+) steps", drive.stdout)
        assert moved and 150 < int(moved.group(1)) < 260 and int(moved.group(2)) < -150
        assert epuck("leds", "--ring", "on").returncode == 0
        bad = epuck("drive", "--left", "5000", "--right", "0")
        assert bad.returncode == 2 and "expected from -1000 to 1000" in bad.stderr
    finally:
        served.send_signal(signal.SIGTERM)
        rest = served.communicate(timeout=10)[0]
    assert "served" in rest
    gone = subprocess.run(
        [sys.executable, "-m", "seeingeye", "epuck", "--port", "/dev/no-such-robot", "ping"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=30,
    )
    assert gone.returncode == 2 and gone.stderr.count("\n") == 1
    assert "cannot open /dev/no-such-robot" in gone.stderr


def _driver(server, latest, **kw):
    from agents.drive import Clock, Driver

    link = EpuckLink(server.port.device, timeout=0.1, retries=2, backoff=(0.02, 0.1))
    assert link.connect(time.monotonic() + 2)
    return Driver(link, Clock(T=6.0, Tc=0.2, speed=60.0), latest, **kw), link


def test_a_stale_pose_holds_the_robot_and_the_step_still_ends(server):
    from base.messages import Pose

    pose = Pose("r", 0.15, 0.15, 0.0, 0.0)
    calls = []

    def latest():  # fresh for the step's start, then never again: the camera lost it
        calls.append(1)
        return pose, time.monotonic() if len(calls) == 1 else 0.0

    driver, link = _driver(server, latest)
    try:
        server.port.epuck.left = server.port.epuck.right = 400
        cell = driver.step(1, (1, 2), "r")
        assert cell == (1, 1)  # where the last pose put it
        assert driver.trouble["stale pose"] > 0
        assert (server.port.epuck.left, server.port.epuck.right) == (0, 0)
    finally:
        link.close()


def test_a_link_lost_mid_step_never_escapes_the_driver(tmp_path):
    from base.messages import Pose

    path = tmp_path / "r.tty"
    s = Server(path)
    sent = []
    pose = Pose("r", 0.15, 0.15, 0.0, 0.0)
    driver, link = _driver(s, lambda: (pose, time.monotonic()), publish=sent.append)
    try:
        timer = threading.Timer(0.03, s.stop)  # the port vanishes during the step
        timer.start()
        cell = driver.step(1, (1, 2), "r")
        timer.join()
        assert cell == (1, 1)
        assert driver.trouble["link"] > 0 and len(sent) == 30  # every sample ran
        s = Server(path)  # the robot is back: the next step reconnects and drives
        link._next_try = 0.0
        driver.step(2, (1, 2), "r")
        assert link.trouble["opened"] == 2
        assert (s.port.epuck.left, s.port.epuck.right) == (0, 0)  # stopped at the step's end
    finally:
        link.close()
        s.stop()


def test_a_robot_left_in_binary_mode_by_a_stray_byte_is_brought_back(server):
    with EpuckLink(server.port.device, timeout=0.1) as link:
        assert link.connect(time.monotonic() + 2)
        link.speed(16, 16)
        link._serial.write(b"\xbc\x10\x00\x10\x00")  # -D 16,16 with no terminator
        link.stop()  # times out once, ends the binary block, then gets through
        assert (server.port.epuck.left, server.port.epuck.right) == (0, 0)
        assert link.trouble["timeout"] >= 1


def test_halt_reconnects_through_the_back_off_rather_than_give_up(server):
    with EpuckLink(server.port.device, backoff=(0.05, 1.0)) as link:
        assert link.connect(time.monotonic() + 2)
        link.speed(500, 500)
        link._drop(OSError("a blip"))  # closed, and the next open waits out the back-off
        with pytest.raises(LinkError):
            link.stop()  # a single try fails at once...
        assert link.halt(within=2.0)  # ...a halt waits and gets through
        assert (server.port.epuck.left, server.port.epuck.right) == (0, 0)
