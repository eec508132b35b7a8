"""The rendered camera and the camera GPS pipeline (SPEC §7): poses within the lab's ±2 mm,
reflections that never become robots, the obstacle map from the empty floor."""

import math

import numpy as np
import pytest
from conftest import ROOT

from camera_gps.detect import associate, find_leds, obstacle_grid, pose_of, poses, triplets
from seeingeye.camera import LED_HEIGHT, Camera, led_spacing
from seeingeye.epuck import CELL, centre, front_leds
from seeingeye.mapfile import read_map
from sim.camera import Renderer, Seen

NAVLAB = read_map(ROOT / "maps" / "navlab.txt")


def camera_for(truth):
    return Camera((truth.shape[0] * CELL, truth.shape[1] * CELL))


@pytest.fixture(scope="module")
def navlab():
    cam = camera_for(NAVLAB)
    renderer = Renderer(cam, NAVLAB, seed=3)
    return cam, renderer, renderer.empty()


def nearest(found, robot):
    return min(found, key=lambda p: math.dist(p[:2], (robot.x, robot.y)))


def test_robots_anywhere_on_the_floor_are_found_within_2_mm(navlab):
    cam, renderer, empty = navlab
    rnd = np.random.default_rng(0)
    free = np.argwhere(NAVLAB == 0)
    for _ in range(5):
        cells = free[rnd.choice(len(free), 6, replace=False)]
        robots = [Seen(*centre(tuple(c)), float(rnd.uniform(-math.pi, math.pi))) for c in cells]
        found = poses(renderer.frame(robots), empty, cam)
        assert len(found) == len(robots)
        for robot in robots:
            x, y, theta = nearest(found, robot)
            assert math.dist((x, y), (robot.x, robot.y)) < 0.003
            assert abs(math.remainder(theta - robot.theta, math.tau)) < 0.1


def test_the_perspective_correction_matters_at_the_edge(navlab):
    cam, _, _ = navlab
    x, y = 0.05, 0.05  # a corner of the floor
    u, v = cam.project(x, y, LED_HEIGHT)
    seen = cam.floor_point(u, v)
    assert math.dist(seen, (x, y)) > 0.02  # the paper: about 3 cm at the edges
    assert math.dist(cam.lifted(*seen, LED_HEIGHT), (x, y)) < 1e-9


def test_the_centre_comes_from_the_real_led_layout_not_am_equals_md():
    a, b, c = (np.array(p) for p in front_leds(0.5, 0.5, 0.7, 0.034))
    x, y, theta = pose_of(a, b, c)
    assert (x, y, theta) == pytest.approx((0.5, 0.5, 0.7))
    m = (b + c) / 2
    paper = m + (m - a)  # AM = MD
    assert math.dist(paper, (0.5, 0.5)) == pytest.approx(0.41 * 0.034, abs=0.001)


def test_reflections_and_a_blocked_led_never_make_a_robot(navlab):
    cam, _, _ = navlab
    spots = [(0.62, 0.81), (1.33, 2.2), (0.9, 1.4), (0.915, 1.42)]
    shiny = Renderer(cam, NAVLAB, reflections=spots, seed=4)
    empty = shiny.empty()  # the reflections come later: the sun moved
    robots = [Seen(*centre((3, 2)), 0.0), Seen(*centre((8, 9)), 1.0, leds=(True, False, True))]
    frame = shiny.frame(robots)
    assert len(find_leds(frame, empty)) == 3 + 2 + len(spots)
    found = poses(frame, empty, cam)
    assert len(found) == 1  # the robot with a blocked LED is not guessed, nor any spot
    assert math.dist(found[0][:2], (robots[0].x, robots[0].y)) < 0.003


def test_two_robots_in_adjacent_cells_are_told_apart(navlab):
    cam, renderer, empty = navlab
    a, b = Seen(*centre((5, 5)), 0.0), Seen(*centre((5, 6)), math.pi)
    found = poses(renderer.frame([a, b]), empty, cam)
    assert len(found) == 2
    assert math.dist(nearest(found, a)[:2], (a.x, a.y)) < 0.003
    assert math.dist(nearest(found, b)[:2], (b.x, b.y)) < 0.003


def test_the_triplet_distances_are_the_ring_s():
    side, base = led_spacing(0.034)
    points = np.array(front_leds(0.0, 0.0, 0.0, 0.034))
    assert math.dist(points[0], points[1]) == pytest.approx(side)
    assert math.dist(points[1], points[2]) == pytest.approx(base)
    assert triplets(points) == [(0, 1, 2)]


def test_tracks_are_associated_optimally_not_greedily():
    previous = [(0.0, 0.0, 0.0), (0.03, 0.0, 0.0)]
    seen = [(0.02, 0.0, 0.0), (0.055, 0.0, 0.0)]
    # greedy would give track 0 the nearest (seen 0, 2 cm) and track 1 seen 1 (2.5 cm)...
    assert associate(previous, seen) == {0: 0, 1: 1}
    # ...and a detection beyond the gate is nobody's
    assert associate([(0.0, 0.0, 0.0)], [(0.2, 0.0, 0.0)]) == {}


@pytest.mark.parametrize("name", ["navlab", "navlab-half", "navlab-double", "office", "open"])
def test_the_obstacle_map_from_the_empty_floor_is_the_map_file(name):
    truth = read_map(ROOT / "maps" / f"{name}.txt")
    cam = camera_for(truth)
    for lighting in (0.0, 0.4):  # with uneven lighting too
        empty = Renderer(cam, truth, lighting=lighting, seed=1).empty()
        assert (obstacle_grid(empty, cam, truth.shape) == truth).all(), (name, lighting)


def test_tracks_keep_their_robots_when_two_pass_close_and_go_stale_when_unseen(navlab):
    from camera_gps.process import Tracker

    cam, renderer, empty = navlab
    tracker = Tracker(period=0.2 / 30)
    a, b = Seen(*centre((5, 5)), 0.0), Seen(*centre((5, 6)), 0.0)
    assert not tracker.bind("obs1", poses(renderer.frame([a, b]), empty, cam))  # two lights
    alone, both = poses(renderer.frame([a]), empty, cam), poses(renderer.frame([a, b]), empty, cam)
    assert [tracker.bind("obs1", alone) for _ in range(3)] == [False, False, True]  # held still
    tracker.start_binding(alone)
    assert [tracker.bind("obs2", both) for _ in range(3)] == [False, False, True]
    for k in range(40):  # side by side, one cell apart, both moving along y
        dy = 0.002 * k
        a2, b2 = Seen(a.x, a.y + dy, 0.0), Seen(b.x, b.y + dy, 0.0)
        seen = tracker.update(poses(renderer.frame([a2, b2]), empty, cam), speed=30)
        assert seen == {"obs1": True, "obs2": True}
        assert math.dist(tracker.tracks["obs1"][:2], (a2.x, a2.y)) < 0.003
        assert math.dist(tracker.tracks["obs2"][:2], (b2.x, b2.y)) < 0.003
    blocked = Seen(a2.x, a2.y, 0.0, leds=(True, False, True))  # obs1's LED is covered
    seen = tracker.update(poses(renderer.frame([blocked, b2]), empty, cam), speed=30)
    assert seen == {"obs1": False, "obs2": True}  # stale, never another robot's pose


def test_a_video_file_is_a_camera_too_and_its_end_is_no_frame(navlab, tmp_path):
    """The real-camera path (OpenCV VideoCapture), fed a video of rendered frames."""
    import cv2

    from camera_gps.process import Captured

    cam, renderer, empty = navlab
    path = tmp_path / "floor.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (1280, 960), False)
    robot = Seen(*centre((6, 9)), 0.5)
    writer.write(empty)
    for _ in range(3):
        writer.write(renderer.frame([robot]))
    writer.release()
    video = Captured(str(path))
    floor = video.empty()
    assert floor.shape == (960, 1280)
    for _ in range(3):
        found = poses(video.frame(), floor, cam)
        assert len(found) == 1 and math.dist(found[0][:2], (robot.x, robot.y)) < 0.004
    assert video.frame() is None  # the end: the process reports it and marks poses stale


def test_one_lost_track_does_not_let_another_steal_its_robot():
    from camera_gps.process import Tracker

    tracker = Tracker(period=0.033)
    tracker.tracks = {"A": (0.5, 0.5, 0.0), "B": (1.5, 1.5, 0.0)}
    tracker.unseen = {"A": 0.0, "B": 0.0}
    for _ in range(90):  # A unseen for 3 s; B seen all along
        tracker.update([(1.5, 1.5, 0.0)], speed=6.0)
    tracker.update([(1.4, 1.5, 0.0)], speed=6.0)  # B missed once; A reappears beside it
    tracker.update([(1.4, 1.5, 0.0), (1.5, 1.5, 0.0)], speed=6.0)
    assert tracker.tracks["B"][:2] == (1.5, 1.5)  # B kept its robot


def test_a_triplet_lit_before_the_request_is_not_bound_to_the_asked_robot():
    from camera_gps.process import Tracker

    tracker = Tracker(period=0.033)
    stray = [(1.0, 1.0, 0.0)]  # a reflection triplet, or a robot whose agent lit early
    tracker.start_binding(stray)
    assert not any(tracker.bind("R1", stray) for _ in range(5))
    both = [(1.0, 1.0, 0.0), (0.4, 0.4, 0.0)]
    assert [tracker.bind("R1", both) for _ in range(3)] == [False, False, True]
    assert tracker.tracks["R1"][:2] == (0.4, 0.4)


def test_robots_close_together_get_no_phantom_pose():
    """A triple mixing two robots' LEDs must not win over both robots' own triples."""
    cam = camera_for(NAVLAB)
    clean = Renderer(cam, NAVLAB, noise=0.0)
    empty = clean.empty()
    a, b = Seen(1.107, 1.970, 1.42), Seen(1.109, 2.044, -0.15)
    found = poses(clean.frame([a, b]), empty, cam)
    assert len(found) == 2
    for robot in (a, b):  # touching, by a strip: a little less precise, never a phantom
        assert math.dist(nearest(found, robot)[:2], (robot.x, robot.y)) < 0.004


def test_a_bright_floor_still_shows_its_leds():
    from sim import camera as rendered

    cam = camera_for(NAVLAB)
    old = rendered.FLOOR
    try:
        rendered.FLOOR = 215.0  # little headroom above the floor for an LED
        bright = Renderer(cam, NAVLAB, seed=5)
        robot = Seen(*centre((6, 9)), 0.5)
        found = poses(bright.frame([robot]), bright.empty(), cam)
    finally:
        rendered.FLOOR = old
    assert len(found) == 1 and math.dist(found[0][:2], (robot.x, robot.y)) < 0.004


def test_gates_are_applied_before_the_assignment_not_after():
    # the cheapest pairing puts track 1 on the far detection; with the gate inside the
    # assignment, track 0 takes the near one instead of both going unmatched
    previous = [(0.0, 0.0, 0.0), (0.1, 0.0, 0.0)]
    seen = [(0.09, 0.0, 0.0)]
    assert associate(previous, seen, [0.095, 0.005]) == {0: 0}
