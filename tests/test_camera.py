"""The rendered camera and the camera GPS pipeline (SPEC §7): poses within the lab's ±2 mm,
reflections that never become robots, the obstacle map from the empty floor."""

import math

import numpy as np
import pytest
from conftest import ROOT
from hypothesis import given, settings
from hypothesis import strategies as st

from base.camera import Camera, calibrated, led_spacing
from base.epuck import LED_HEIGHT, front_leds
from base.errors import InputError
from base.floor import CELL, centre
from base.mapfile import read_map
from base.messages import Pose
from camera_gps.detect import associate, find_leds, obstacle_grid, pose_of, poses, triplets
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


@pytest.mark.parametrize("name", sorted(p.stem for p in (ROOT / "maps").glob("*.txt")))
def test_the_obstacle_map_from_the_empty_floor_is_the_map_file(name):
    truth = read_map(ROOT / "maps" / f"{name}.txt")
    cam = camera_for(truth)
    for lighting in (0.0, 0.4):  # with uneven lighting too
        empty = Renderer(cam, truth, lighting=lighting, seed=1).empty()
        assert (obstacle_grid(empty, cam, truth.shape) == truth).all(), (name, lighting)


def test_tracks_keep_their_robots_when_two_pass_close_and_go_stale_when_unseen(navlab):
    from camera_gps.tracks import Tracker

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

    from camera_gps.frames import open_source

    cam, renderer, empty = navlab
    path = tmp_path / "floor.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (1280, 960), False)
    robot = Seen(*centre((6, 9)), 0.5)
    writer.write(empty)
    for _ in range(3):
        writer.write(renderer.frame([robot]))
    writer.release()
    video = open_source(f"video:{path}", None, cam, None)  # type: ignore[arg-type]
    floor = video.empty()
    assert floor.shape == (960, 1280)
    for _ in range(3):
        found = poses(video.frame(), floor, cam)
        assert len(found) == 1 and math.dist(found[0][:2], (robot.x, robot.y)) < 0.004
    assert video.frame() is None  # the end: the process reports it and marks poses stale


@pytest.mark.parametrize(
    ("spec", "said"),
    [
        ("webcam", "expected device:N, video:PATH or MODULE:FACTORY"),
        ("device:front", "a device is a VideoCapture index"),
        ("video:/nowhere/floor.avi", "cannot open '/nowhere/floor.avi'"),
        ("sim.nothing:rendered", "No module named 'sim.nothing'"),
        ("sim.frames:painted", "has no attribute 'painted'"),
    ],
)
def test_a_frame_source_misnamed_is_one_line(spec, said):
    from camera_gps.frames import open_source

    with pytest.raises(SystemExit) as refused:
        open_source(spec, None, None, None)  # type: ignore[arg-type]
    assert said in str(refused.value) and "\n" not in str(refused.value)


def test_the_rendered_camera_is_a_frame_source_that_knows_the_truth(navlab):
    from camera_gps.frames import FrameSource, Truthful
    from sim.frames import Rendered

    cam, _renderer, _empty = navlab
    source: FrameSource = Rendered(cam, NAVLAB)
    assert isinstance(source, Truthful) and source.nearest(0.5, 0.5) is None
    source.on_truth("robot/obs1/truth", Pose("obs1", *centre((6, 9)), 0.0, 0.0, leds=1 | 2 | 128))
    assert source.nearest(0.0, 0.0) == "obs1"
    assert len(poses(source.frame(), source.empty(), cam)) == 1


def test_one_lost_track_does_not_let_another_steal_its_robot():
    from camera_gps.tracks import Tracker

    tracker = Tracker(period=0.033)
    tracker.tracks = {"A": (0.5, 0.5, 0.0), "B": (1.5, 1.5, 0.0)}
    tracker.unseen = {"A": 0.0, "B": 0.0}
    for _ in range(90):  # A unseen for 3 s; B seen all along
        tracker.update([(1.5, 1.5, 0.0)], speed=6.0)
    tracker.update([(1.4, 1.5, 0.0)], speed=6.0)  # B missed once; A reappears beside it
    tracker.update([(1.4, 1.5, 0.0), (1.5, 1.5, 0.0)], speed=6.0)
    assert tracker.tracks["B"][:2] == (1.5, 1.5)  # B kept its robot


def test_a_triplet_lit_before_the_request_is_not_bound_to_the_asked_robot():
    from camera_gps.tracks import Tracker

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


def mounted_askew(truth):
    """A camera as a person mounts one: turned 2°, shifted, zoomed out 5 %, slightly tilted
    (a projective term), its lens 6 cm off the floor's centre, 2.4 m up."""
    ideal = camera_for(truth)
    x0, y0 = ideal.below
    turn = math.radians(2.0)
    c, s = math.cos(turn) * 0.95, math.sin(turn) * 0.95
    warp = np.array(
        [[c, -s, x0 - c * x0 + s * y0 + 0.02], [s, c, y0 - s * x0 - c * y0 - 0.01], [0, 0, 1]]
    )
    warp[2, :2] = (0.01, -0.008)  # the tilt
    warp[2, 2] = 1 - 0.01 * x0 + 0.008 * y0  # unchanged at the centre
    matrix = ideal.matrix @ warp
    nadir = (x0 + 0.06, y0 - 0.04)
    return Camera(ideal.floor, 2.4, homography=tuple((matrix / matrix[2, 2]).ravel()), nadir=nadir)


def marked_points(cam, truth, rnd):
    """Floor corners and obstacle corners a person clicks on, to ±0.3 px."""
    rows, cols = truth.shape
    spots = [(0, 0), (rows, 0), (0, cols), (rows, cols), (6, 8), (12, 12), (14, 21), (3, 19)]
    marks = []
    for r, c in spots:
        u, v = cam.project(r * CELL, c * CELL)
        marks.append(
            (
                float(u) + rnd.uniform(-0.3, 0.3),
                float(v) + rnd.uniform(-0.3, 0.3),
                r * CELL,
                c * CELL,
            )
        )
    return marks


def test_a_homography_from_marked_points_finds_robots_under_an_askew_camera():
    true = mounted_askew(NAVLAB)
    renderer = Renderer(true, NAVLAB, seed=4)
    empty = renderer.empty()
    rnd = np.random.default_rng(5)
    fitted, worst = calibrated(
        true.floor, marked_points(true, NAVLAB, rnd), height=2.4, nadir=true.nadir
    )
    assert worst < 1.0
    assert (obstacle_grid(empty, fitted, NAVLAB.shape) == NAVLAB).all()
    free = np.argwhere(NAVLAB == 0)
    cells = free[rnd.choice(len(free), 6, replace=False)]
    robots = [Seen(*centre(tuple(c)), float(rnd.uniform(-math.pi, math.pi))) for c in cells]
    frame = renderer.frame(robots)
    found = poses(frame, empty, fitted)
    assert len(found) == len(robots)
    for robot in robots:
        x, y, _ = nearest(found, robot)
        assert math.dist((x, y), (robot.x, robot.y)) < 0.003  # as with the ideal camera
    # the ideal pinhole's parameters do not describe this camera: centimetres off
    naive = poses(frame, empty, camera_for(NAVLAB))
    assert max(min(math.dist(p[:2], (r.x, r.y)) for p in naive) for r in robots) > 0.02


@pytest.mark.parametrize(
    ("points", "says"),
    [
        ([(0, 0, 0, 0), (10, 0, 0.1, 0), (0, 10, 0, 0.1)], "at least 4 points"),
        ([(0, 0, 0, 0), (10, 0, 0.1, 0), (20, 0, 0.2, 0), (30, 0, 0.3, 0)], "no homography"),
        (
            [(0, 0, 0, 0), (100, 0, 0, 1), (0, 100, 1, 0), (100, 100, 1, 1), (50, 90, 0.5, 0.5)],
            "misses a marked point by",
        ),
    ],
)
def test_a_bad_calibration_is_one_clear_error(points, says):
    with pytest.raises(InputError, match=says):
        calibrated((2.0, 2.7), points)


def test_recorded_frames_carry_their_detections_as_foxglove_image_annotations(navlab):
    from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations

    from base.messages import Frame, decode, encode
    from camera_gps.process import snapshot
    from camera_gps.tracks import Tracker
    from seeingeye import views

    cam, renderer, empty = navlab
    a, b = Seen(*centre((5, 5)), 0.3), Seen(*centre((12, 20)), -1.0)
    tracker = Tracker(period=0.2 / 30)
    tracker.tracks = {"obs1": (a.x, a.y, a.theta), "obs2": (b.x, b.y, b.theta)}
    tracker.unseen = {"obs1": 0.0, "obs2": 0.0}
    frame = renderer.frame([a])  # obs2 is out of sight: its track is stale
    seen = tracker.update(poses(frame, empty, cam), speed=30)
    sent = snapshot(frame, empty, cam, tracker, seen, 1.5)
    got = decode(encode(sent), Frame)
    assert (got.width, got.height) == (640, 480) and got.data[:2] == b"\xff\xd8"  # a JPEG
    # read back by Foxglove's own compiled schema, as the app reads /views/camera_marks
    view = ImageAnnotations.FromString(views.marks(got, 1_500_000_000).encode())
    assert len(view.points[0].points) == 3  # obs1's three LEDs
    ring = {
        t.text: (c.position, c.outline_color) for t, c in zip(view.texts, view.circles, strict=True)
    }
    for robot, truth in (("obs1", a), ("obs2", b)):
        u, v = cam.project(truth.x, truth.y, LED_HEIGHT)
        position, _ = ring[robot]
        assert math.dist((position.x, position.y), (u / 2, v / 2)) < 2
    assert ring["obs1"][1].g > 0.5 and ring["obs2"][1].r > 0.5  # seen green, stale red
    spots = [(p.x, p.y) for p in view.points[0].points]
    for lx, ly in front_leds(a.x, a.y, a.theta, 0.034):
        u, v = cam.project(lx, ly, LED_HEIGHT)
        assert min(math.dist(s, (u / 2, v / 2)) for s in spots) < 1


def test_a_robot_out_of_view_goes_stale_and_the_others_keep_their_own_poses():
    from camera_gps.tracks import Tracker

    cam = Camera((NAVLAB.shape[0] * CELL, NAVLAB.shape[1] * CELL), margin=-0.3)  # zoomed in
    renderer = Renderer(cam, NAVLAB, seed=6)
    empty = renderer.empty()
    inside, corner = Seen(*centre((9, 13)), 0.5), Seen(*centre((10, 13)), 0.5)
    tracker = Tracker(period=0.2 / 30)
    tracker.tracks = {"obs1": (inside.x, inside.y, 0.5), "obs2": (corner.x, corner.y, 0.5)}
    tracker.unseen = {"obs1": 0.0, "obs2": 0.0}
    assert tracker.update(poses(renderer.frame([inside, corner]), empty, cam), 30) == {
        "obs1": True,
        "obs2": True,
    }
    gone = Seen(*centre((0, 0)), 0.5)  # obs2 drives off the frame's edge into a corner
    u, v = cam.project(gone.x, gone.y)  # off the frame
    assert u < 0 and v < 0
    for _ in range(10):
        seen = tracker.update(poses(renderer.frame([inside, gone]), empty, cam), 30)
        assert seen == {"obs1": True, "obs2": False}
        assert math.dist(tracker.tracks["obs1"][:2], (inside.x, inside.y)) < 0.003
        assert math.dist(tracker.tracks["obs2"][:2], (corner.x, corner.y)) < 0.003  # held


def test_record_frame_draws_a_recorded_frame_and_its_detections(navlab, tmp_path):
    import subprocess
    import sys

    import cv2
    from mcap.writer import Writer

    from base.messages import encode
    from camera_gps.process import snapshot
    from camera_gps.tracks import Tracker

    cam, renderer, empty = navlab
    a = Seen(*centre((5, 5)), 0.3)
    tracker = Tracker(period=0.2 / 30)
    tracker.tracks, tracker.unseen = {"obs1": (a.x, a.y, a.theta)}, {"obs1": 0.0}
    frame = renderer.frame([a])
    shot = snapshot(frame, empty, cam, tracker, tracker.update(poses(frame, empty, cam), 30), 1.0)
    path = tmp_path / "run.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start()
        channel = writer.register_channel("raw/camera/frame", "msgpack", 0)
        for k in range(3):
            writer.add_message(channel, (k + 1) * 10**9, encode(shot), (k + 1) * 10**9)
        writer.finish()
    done = subprocess.run(
        [sys.executable, "-m", "seeingeye", "record", "frame", str(path), "--at", "1"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert "the frame 1.0 s in, 3 LED spots, 1 of 1 robots seen" in done.stdout
    image = cv2.imread(str(tmp_path / "run.png"))
    u, v = cam.project(a.x, a.y, LED_HEIGHT)
    ring = image[round(v / 2) - 16 : round(v / 2) + 17, round(u / 2) - 16 : round(u / 2) + 17]
    green = (ring[:, :, 1] > 150) & (ring[:, :, 0] < 100) & (ring[:, :, 2] < 100)
    assert green.sum() > 30  # the seen robot's ring is drawn
    bare = tmp_path / "bare.mcap"
    with bare.open("wb") as f:
        writer = Writer(f)
        writer.start()
        writer.finish()
    refused = subprocess.run(
        [sys.executable, "-m", "seeingeye", "record", "frame", str(bare)],
        capture_output=True,
        text=True,
    )
    assert refused.returncode == 2 and "no camera frames" in refused.stderr


def test_a_camera_started_again_takes_up_its_tracks_where_the_robots_held(navlab, tmp_path):
    """The checkpoint keeps the empty floor, the map and the last poses; the new camera places
    every robot found within a cell of where it was, in a frame of its own, and no other."""
    from camera_gps.checkpoint import Checkpoint
    from camera_gps.tracks import Tracker

    cam, renderer, empty = navlab
    first = Checkpoint(tmp_path / "camera.checkpoint.json")
    assert first.load() is None  # a first start
    first.start(empty, ["#..", "..."])
    robots = {"obs1": Seen(*centre((4, 3)), 0.0), "obs2": Seen(*centre((4, 5)), 1.0)}
    found = poses(renderer.frame(list(robots.values())), empty, cam)
    before = Tracker(0.2)
    for robot in robots:
        before.tracks[robot] = nearest(found, robots[robot])
    first.save(before.tracks)

    saved = Checkpoint(tmp_path / "camera.checkpoint.json").load()
    assert saved is not None and saved.rows == ["#..", "..."]
    assert np.array_equal(saved.empty, empty)
    # obs1 held, a little off; obs2 is two cells away (another robot's place): not obs2's
    moved = [Seen(robots["obs1"].x + 0.02, robots["obs1"].y, 0.1), Seen(*centre((4, 8)), 1.0)]
    after = Tracker(0.2)
    placed = after.resume(saved.tracks, poses(renderer.frame(moved), empty, cam), CELL)
    assert placed == ["obs1"]
    assert math.dist(after.tracks["obs1"][:2], (moved[0].x, moved[0].y)) < 0.004


def test_a_checkpoint_that_cannot_be_read_is_a_first_start(tmp_path, caplog):
    from camera_gps.checkpoint import Checkpoint

    path = tmp_path / "camera.checkpoint.json"
    path.write_text('{"rows": [], "tracks": {"obs1": [1, 2]}, "stamp": 0}')  # a short pose
    assert Checkpoint(path).load() is None
    assert "starting afresh" in caplog.text


@settings(max_examples=300, deadline=None)
@given(
    st.integers(0, 7).flatmap(
        lambda n: st.integers(0, 7).flatmap(
            lambda m: st.lists(
                st.sampled_from([0.0, 1.0, 2.0, 0.013, 0.05, 0.3, 1e6]) | st.floats(0, 5),
                min_size=n * m,
                max_size=n * m,
            ).map(lambda values: np.array(values, dtype=float).reshape(n, m))
        )
    )
)
def test_the_assignment_costs_what_scipys_costs_on_any_matrix(cost):
    """Ties (repeated values) and the tracker's gate (1e6) included; any shape, empty too."""
    from scipy.optimize import linear_sum_assignment

    from base.assignment import assign

    rows, cols = assign(cost)
    want_rows, want_cols = linear_sum_assignment(cost)
    assert len(rows) == len(want_rows) == min(cost.shape)
    assert len(set(rows.tolist())) == len(rows) and len(set(cols.tolist())) == len(cols)
    assert list(rows) == sorted(rows)
    assert cost[rows, cols].sum() == pytest.approx(cost[want_rows, want_cols].sum(), abs=1e-9)


def test_the_assignment_refuses_what_is_no_cost_matrix():
    from base.assignment import assign

    for bad in (np.zeros(3), np.array([[1.0, np.inf]]), np.array([[np.nan]])):
        with pytest.raises(ValueError, match="finite costs"):
            assign(bad)
