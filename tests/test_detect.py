"""The LED detector judged on frames it did not draw: `sim/optics.py`'s own 3-D lens model,
under each condition a real camera varies, the camera fitted as a user fits it (eight floor
points clicked to ±0.3 px). Robots stand all over the floor, the edge cells included."""

from __future__ import annotations

import math

import numpy as np
import pytest

from base.camera import calibrated
from base.floor import CELL, centre
from base.mapfile import read_map
from camera_gps.detect import find_leds, sightings, spots
from seeingeye.paths import MAPS
from sim.camera import Seen
from sim.optics import CONDITIONS, Optics

NAVLAB = read_map(MAPS / "navlab.txt")
FLOOR = (NAVLAB.shape[0] * CELL, NAVLAB.shape[1] * CELL)
UNDISTORTED = [name for name in CONDITIONS if "distorted" not in name]


def edge_cells(truth: np.ndarray) -> list[tuple[int, int]]:
    """Free cells on the floor's border: where perspective and the lens are at their worst."""
    rows, cols = truth.shape
    free = [(int(r), int(c)) for r, c in np.argwhere(truth == 0)]
    return [(r, c) for r, c in free if r in (0, rows - 1) or c in (0, cols - 1)]


def teams(truth: np.ndarray, rnd: np.random.Generator, frames: int) -> list[list[Seen]]:
    """Seven robots a frame: the first frames walk the border cells, the rest anywhere."""
    edges = edge_cells(truth)
    free = np.argwhere(truth == 0)
    out = []
    for k in range(frames):
        if 7 * k < len(edges) and k < frames // 2:
            cells = [edges[i] for i in rnd.choice(len(edges), 7, replace=False)]
        else:
            cells = [tuple(free[i]) for i in rnd.choice(len(free), 7, replace=False)]
        out.append([Seen(*centre(c), float(rnd.uniform(-math.pi, math.pi))) for c in cells])
    return out


@pytest.fixture(scope="module", params=UNDISTORTED)
def seen_under(request):
    """Per condition: every robot's pose error (metres), how many were missed, false robots."""
    name = request.param
    rnd = np.random.default_rng(abs(hash(name)) % 1000)
    setup = CONDITIONS[name].setup(NAVLAB)
    optics = Optics(NAVLAB, setup, seed=1)
    empty = Optics(NAVLAB, setup, seed=2).empty()
    camera, worst = calibrated(
        FLOOR, optics.clicked(8, 0.3, rnd), height=optics.height, nadir=optics.nadir
    )
    assert worst < 1.0
    errors, missed, false = [], 0, 0
    for robots in teams(NAVLAB, rnd, 6):
        found = [pose for pose, _ in sightings(optics.frame(robots), empty, camera)]
        used = set()
        for robot in robots:
            near = [i for i, p in enumerate(found) if math.dist(p[:2], (robot.x, robot.y)) < 0.02]
            if not near:
                missed += 1
                continue
            i = min(near, key=lambda i: math.dist(found[i][:2], (robot.x, robot.y)))
            used.add(i)
            errors.append(math.dist(found[i][:2], (robot.x, robot.y)))
        false += len(found) - len(used)
    return name, errors, missed, false


def test_every_condition_finds_every_robot_within_2_mm_rms_and_6_mm_at_worst(seen_under):
    name, errors, missed, false = seen_under
    assert missed == 0, f"{name}: {missed} robots missed"
    assert false == 0, f"{name}: {false} false robots"
    rms = math.sqrt(np.mean(np.square(errors)))
    assert rms <= 0.002, f"{name}: RMS {rms * 1e3:.2f} mm"
    assert max(errors) <= 0.006, f"{name}: worst {max(errors) * 1e3:.2f} mm"


def test_the_edge_cells_are_in_the_trial():
    rows, cols = NAVLAB.shape
    edges = edge_cells(NAVLAB)
    assert {r for r, _ in edges} >= {0, rows - 1} and {c for _, c in edges} >= {0, cols - 1}


def test_a_dim_led_is_found_on_the_dark_body():
    """The dim condition's LEDs peak at the white floor's level on a dark body (the old rule,
    that an LED outshines the floor, missed every one: docs/camera.md). Each is a spot."""
    setup = CONDITIONS["dim"].setup(NAVLAB)
    optics = Optics(NAVLAB, setup, seed=1)
    empty = Optics(NAVLAB, setup, seed=2).empty()
    frame = optics.frame([Seen(*centre((9, 14)), 0.4)])
    found = spots(frame, empty)
    assert len(found.points) == 3
    assert (found.margins > 1.0).all()


def test_a_brighter_led_has_a_wider_margin():
    margins = []
    for name in ("dim", "nominal"):
        setup = CONDITIONS[name].setup(NAVLAB)
        optics = Optics(NAVLAB, setup, seed=1)
        empty = Optics(NAVLAB, setup, seed=2).empty()
        found = spots(optics.frame([Seen(*centre((9, 14)), 0.4)]), empty)
        margins.append(found.margins.min())
    assert margins[0] < margins[1]


def test_reflections_alone_never_make_a_robot():
    setup = CONDITIONS["reflections"].setup(NAVLAB)
    optics = Optics(NAVLAB, setup, seed=1)
    empty = Optics(NAVLAB, setup, seed=2).empty()
    camera, _ = calibrated(FLOOR, optics.clicked(8, 0.3), height=optics.height, nadir=optics.nadir)
    for _ in range(10):
        assert sightings(optics.frame([]), empty, camera) == []


def test_an_unchanged_frame_has_no_spots():
    setup = CONDITIONS["noisy"].setup(NAVLAB)
    optics = Optics(NAVLAB, setup, seed=1)
    empty = optics.empty()
    assert len(find_leds(optics.empty(), empty)) == 0


def test_the_camera_says_which_robot_s_leds_are_too_dim():
    from camera_gps.process import Figures

    figures = Figures()
    for margin in (6.0, 7.5, 5.2):
        figures.margin("obs1", margin)
    for margin in (1.4, 1.9, 2.6):
        figures.margin("obs2", margin)
    figures.margin("obs3", None)  # not seen: nothing to say
    said = figures.said_margins()
    assert "obs1 ×6.0 (least ×5.2)" in said and "obs2 ×1.9 (least ×1.4)" in said
    assert "thin for obs2:" in said and "obs3" not in said


def test_an_empty_frame_taken_with_the_robots_on_their_starts_still_gives_the_map():
    """A real camera's empty floor has the robots on it, LEDs off: each dark body covers most
    of its start cell. The cells under them come from the map file (the camera's map for the
    radar, and lab check's floor check), and the robots are still found as they move off."""
    from base.launchfile import load
    from base.mapfile import format_map
    from camera_gps.detect import floor_seen, obstacle_grid, poses
    from camera_gps.process import floor_map
    from seeingeye.commands.lab import check_floor
    from seeingeye.paths import LAUNCH

    starts = [robot.start for robot in load(LAUNCH / "navlab-paper.toml").robots]
    optics = Optics(NAVLAB, CONDITIONS["nominal"].setup(NAVLAB), seed=1)
    camera, _ = calibrated(FLOOR, optics.clicked(8, 0.3), height=optics.height, nadir=optics.nadir)
    empty = optics.frame([Seen(*centre(s), 0.0, (False, False, False)) for s in starts])
    seen = obstacle_grid(empty, camera, NAVLAB.shape)
    assert {tuple(map(int, c)) for c in np.argwhere(seen != NAVLAB)} == set(starts)
    assert (floor_seen(empty, camera, NAVLAB, starts) == NAVLAB).all()
    assert floor_map(empty, camera, NAVLAB, starts) == format_map(NAVLAB)
    assert check_floor(empty, camera, NAVLAB, starts).ok is True
    assert check_floor(empty, camera, NAVLAB).ok is False  # named, without the starts
    rnd = np.random.default_rng(7)
    free = np.argwhere(NAVLAB == 0)
    for _ in range(4):
        cells = [tuple(free[i]) for i in rnd.choice(len(free), 4, replace=False)] + starts[:1]
        robots = [Seen(*centre(c), float(rnd.uniform(-math.pi, math.pi))) for c in cells]
        found = poses(optics.frame(robots), empty, camera)
        assert len(found) == len(robots)
        for robot in robots:
            assert min(math.dist(p[:2], (robot.x, robot.y)) for p in found) < 0.003
