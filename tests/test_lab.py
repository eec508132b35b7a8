"""`seeingeye lab check`, the lab's preflight, without hardware: the simulated world's virtual
e-pucks behind pseudo-terminals (the agents' own link talks to them) and the rendered camera
(frames of the world's true poses and LED states, through the camera's frame-source
protocol, into the camera's own detector)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest
from conftest import LAUNCH, ROOT, shipped

from base.camera import Camera
from base.floor import CELL
from base.launchfile import CameraSetup, Robot, load
from seeingeye.cli import main
from seeingeye.commands.lab import (
    PORT_TIMEOUT,
    PORT_TRIES,
    check_calibration,
    check_floor,
    check_port,
    line,
)
from sim.camera import Renderer

#: floor points (metres) marked in the tests' calibration
MARKED = [(0.0, 0.0), (0.0, 2.7), (2.0, 2.7), (2.0, 0.0), (1.0, 1.3), (0.5, 2.0)]


def marks(config, nudge: float = 0.0) -> list[list[float]]:
    """The marked points as the ideal camera sees them, read off to 0.1 px, the last one
    `nudge` pixels off."""
    camera = Camera(config.floor)
    out = []
    for x, y in MARKED:
        u, v = (round(float(p), 1) for p in camera.project(x, y))
        out.append([u, v, x, y])
    out[-1][0] += nudge
    return out


def lab_file(tmp_path: Path, *, port: str = "") -> Path:
    """navlab-camera.toml at speed 2 (Tc = 100 ms of wall time, which a rendered frame keeps
    on a busy machine), calibrated by marked points; obs2 a real e-puck on `port` if given."""
    text = shipped("navlab-camera.toml").replace("speed = 6.0", "speed = 2.0")
    assert "speed = 2.0" in text
    if port:
        obs2 = 'id = "obs2"\nrole = "observer"\nstart = [6, 3]\n'
        assert obs2 in text
        text = text.replace(obs2, f'{obs2}port = "{port}"\n')
    config = load(LAUNCH / "navlab-camera.toml")
    path = tmp_path / "lab.toml"
    path.write_text(text + f"\n[camera_gps]\npoints = {marks(config)}\n", encoding="utf-8")
    return path


def lab_check(path: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "seeingeye", "lab", "check", str(path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
    )


def world_gone(out: str) -> bool:
    """The simulated world the check started has ended."""
    (pid,) = re.findall(r"simulated world \(pid (\d+)", out)
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return True
    return False


def test_lab_check_passes_every_check_on_virtual_epucks_and_the_rendered_camera(tmp_path):
    done = lab_check(lab_file(tmp_path))
    out = done.stdout
    assert done.returncode == 0, out + done.stderr
    checks = [s for s in out.splitlines() if s and s[0] in "✓✗–"]
    assert len(checks) == 12 and all(s.startswith("✓ ") for s in checks), out
    for robot in ("obs1", "obs2", "obs3", "actor"):
        assert re.search(rf"^✓ {robot} .*\(simulated\): Version .*round trip", out, re.M), out
        assert f"✓ {robot} identity: lit alone" in out
    assert "✓ robots seen: 4 triplets" in out
    assert "✓ floor grid: 0 of 540 cells differ" in out
    assert "✓ calibration: worst reprojection error 0.0" in out
    assert re.search(r"✓ camera rate: [\d.]+ frames/s .* needs 10\.0/s", out)
    assert out.splitlines()[-1] == "lab check: all 12 checks passed"
    assert "Traceback" not in done.stderr
    assert world_gone(out)


def test_a_dead_port_fails_its_robot_by_name_and_every_other_robot_is_still_checked(tmp_path):
    missing = tmp_path / "rfcomm1"  # no such device: not bound
    done = lab_check(lab_file(tmp_path, port=str(missing)))
    out = done.stdout
    assert done.returncode == 1, out + done.stderr
    assert f"✗ obs2 {missing}: no such device (is it paired and bound? see docs/lab.md §1)" in out
    for robot in ("obs1", "obs3", "actor"):
        assert re.search(rf"^✓ {robot} .*round trip", out, re.M), out
        assert f"✓ {robot} identity" in out
    assert "✗ obs2 identity: its LEDs cannot be lit" in out
    assert "✗ robots seen: 3 triplets with the front LEDs of 3 of 4 robots lit (obs2" in out
    last = out.splitlines()[-1]
    assert last.startswith("lab check: 3 of 12 checks failed:") and "obs2" in last
    assert world_gone(out)


def test_a_port_no_firmware_answers_fails_within_its_bound():
    master, slave = os.openpty()  # a device that opens, and nobody behind it
    try:
        device = os.ttyname(slave)
        robot = Robot("obs2", "observer", (5, 2), port=device)
        started = time.monotonic()
        result, link = check_port(robot, device, 0.2)
        took = time.monotonic() - started
    finally:
        os.close(master)
        os.close(slave)
    budget = PORT_TIMEOUT * PORT_TRIES
    assert link is None and result.ok is False
    assert line(result) == (
        f"✗ obs2 {device}: no answer in {budget:g} s (is it paired and bound? see docs/lab.md §1)"
    )
    assert budget <= took < budget + 1.0


def test_the_floor_check_names_the_cells_that_differ_from_the_map_file(navlab):
    camera = Camera((navlab.shape[0] * CELL, navlab.shape[1] * CELL))
    empty = Renderer(camera, navlab).empty()
    assert check_floor(empty, camera, navlab).ok is True
    drawn = navlab.copy()
    drawn[4, 9] = 1 - drawn[4, 9]
    drawn[10, 20] = 1 - drawn[10, 20]
    result = check_floor(empty, camera, drawn)
    assert result.ok is False
    dark = lambda cell: "dark" if navlab[cell] else "free"  # noqa: E731
    assert result.figure.startswith(
        f"2 of 540 cells differ from the map file: ⟨5, 10⟩ {dark((4, 9))}, "
        f"⟨11, 21⟩ {dark((10, 20))}"
    )


def test_the_calibration_check_weighs_the_worst_marked_point():
    config = load(LAUNCH / "navlab-camera.toml")
    assert check_calibration(config).ok is None  # no points: the rendered camera's pinhole
    real = replace(config, camera="real")
    assert check_calibration(real).ok is False  # a real camera without points is centimetres off
    good = replace(config, camera_gps=CameraSetup(points=[tuple(p) for p in marks(config)]))
    assert check_calibration(good).ok is True
    off = replace(config, camera_gps=CameraSetup(points=[tuple(p) for p in marks(config, 4.0)]))
    result = check_calibration(off)
    assert result.ok is False and "point 6, at (0.5, 2) m" in result.figure
    worst = float(re.search(r"error ([\d.]+) px", result.figure).group(1))
    assert 1.5 < worst <= 3.0  # a slip the launch file's reader lets through


@pytest.mark.parametrize(
    ("text", "says"),
    [(None, "cannot read: No such file or directory"), ("map = [", "not TOML")],
)
def test_a_launch_file_that_cannot_be_read_is_one_line_and_status_2(tmp_path, capsys, text, says):
    path = tmp_path / "lab.toml"
    if text is not None:
        path.write_text(text, encoding="utf-8")
    assert main(["lab", "check", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith(f"seeingeye: error: {path}: ") and says in err
