"""Lens distortion: measured on checkerboard shots (camera_gps/lens.py), carried by the camera
model (base/camera.py) and the launch file's [camera_gps] lens_matrix and distortion, and
printed by `seeingeye camera lens`. The shots, the floor and the robots are rendered through
sim/optics.py's own lens (barrel distortion, k1 = −0.15, k2 = 0.05: the frame's corners pulled
in by about 60 px), which shares no code with the model under test."""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace

import cv2
import numpy as np
import pytest
from conftest import MAPS, ROOT

from base.camera import Camera, calibrated, distort, undistort
from base.errors import InputError
from base.floor import centre
from base.grid import FREE
from base.launchfile import LaunchConfig, load
from base.mapfile import read_map
from camera_gps.detect import poses
from camera_gps.lens import MIN_REACH, LensFit, calibrate_lens, reach
from seeingeye import cli
from seeingeye.commands.lens import lens_text
from sim.camera import Seen
from sim.optics import CONDITIONS, Optics, floor_size, spread_board_poses

NAVLAB = read_map(MAPS / "navlab.txt")
FLOOR = floor_size(NAVLAB)
PATTERN, SQUARE = (9, 6), 0.025


@pytest.fixture(scope="module")
def optics() -> Optics:
    return Optics(NAVLAB, CONDITIONS["distorted"].setup(NAVLAB), seed=1)


@pytest.fixture(scope="module")
def shots(optics) -> list[np.ndarray]:
    """15 checkerboard shots through the distorted lens, about 0.3 s each, held over the
    whole frame, its corners too (sim.optics.spread_board_poses: its own `board_pose` keeps
    the board near the frame's middle, and a lens fit must be measured in the corners)."""
    poses = spread_board_poses(optics.setup.lens, PATTERN, SQUARE, 15, np.random.default_rng(2))
    return [optics.checkerboard(PATTERN, SQUARE, pose=pose).image for pose in poses]


@pytest.fixture(scope="module")
def fit(shots):
    return calibrate_lens(shots, PATTERN, SQUARE)


def lens_camera(optics: Optics, fit, points) -> tuple[Camera, float]:
    return calibrated(
        FLOOR,
        points,
        height=optics.height,
        nadir=optics.nadir,
        lens_matrix=fit.matrix,
        distortion=fit.distortion,
    )


def floor_errors(optics: Optics, camera: Camera, step: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """For every `step`-th pixel seeing the floor (its edges and corners included): how far
    camera.floor_point puts it from where the true lens sees it (metres); and the same for
    the floor's four corners."""
    v, u = np.mgrid[0 : optics.setup.lens.height : step, 0 : optics.setup.lens.width : step]
    u, v = u.ravel().astype(float), v.ravel().astype(float)
    true = optics.camera.floor_at(u, v, 0.0)
    on = ((true[:, :2] >= 0) & (true[:, :2] <= FLOOR)).all(axis=1)
    x, y = camera.floor_point(u[on], v[on])
    grid = np.hypot(x - true[on, 0], y - true[on, 1])
    corners = np.array([(0, 0, 0), (FLOOR[0], 0, 0), (FLOOR[0], FLOOR[1], 0), (0, FLOOR[1], 0)])
    seen = optics.camera.project(corners)
    x, y = camera.floor_point(seen[:, 0], seen[:, 1])
    return grid, np.hypot(x - corners[:, 0], y - corners[:, 1])


# -- the model: OpenCV's distortion in numpy ------------------------------------------------

K = (1124.0, 0.0, 641.0, 0.0, 1120.0, 478.0, 0.0, 0.0, 1.0)
MODELS = {
    4: (-0.15, 0.05, 0.001, -0.0005),
    5: (-0.15, 0.05, 0.001, -0.0005, 0.01),
    8: (-0.2, 0.05, 0.001, -0.0005, 0.01, 0.1, 0.02, 0.01),
    12: (-0.2, 0.05, 0.001, -0.0005, 0.01, 0.1, 0.02, 0.01, 0.001, 0.002, -0.001, 0.0005),
}


@pytest.mark.parametrize("count", sorted(MODELS))
def test_distort_is_opencvs_model_and_undistort_its_inverse(count):
    coefficients = MODELS[count]
    v, u = np.mgrid[0:960:13, 0:1280:13].astype(float)
    du, dv = distort(K, coefficients, u, v)
    rays = np.stack([(u - K[2]) / K[0], (v - K[5]) / K[4], np.ones_like(u)], -1).reshape(-1, 3)
    zero = np.zeros(3)
    theirs = cv2.projectPoints(rays, zero, zero, np.reshape(K, (3, 3)), np.array(coefficients))
    theirs = theirs[0].reshape(-1, 2)
    assert np.abs(theirs[:, 0] - du.ravel()).max() < 1e-9
    assert np.abs(theirs[:, 1] - dv.ravel()).max() < 1e-9
    back_u, back_v = undistort(K, coefficients, du, dv)
    assert np.hypot(back_u - u, back_v - v).max() < 1e-5  # to cv2.undistortPoints' 1e-6 px


def test_a_camera_with_a_lens_projects_and_maps_back_and_keeps_it_sized():
    camera = Camera(FLOOR, lens_matrix=K, distortion=MODELS[5])
    plain = Camera(FLOOR)
    x, y = np.meshgrid(np.linspace(0, FLOOR[0], 9), np.linspace(0, FLOOR[1], 11))
    u, v = camera.project(x, y)
    assert np.hypot(*np.subtract(camera.floor_point(u, v), (x, y))).max() < 1e-8
    pu, pv = plain.project(x, y)  # the lens bends the frame's corners by tens of pixels
    assert np.hypot(u - pu, v - pv).max() > 30
    assert np.hypot(*np.subtract(camera.undistorted(u, v), (pu, pv))).max() < 1e-5
    resized = camera.sized(640, 480)
    assert (resized.lens_matrix, resized.distortion) == (K, MODELS[5])


# -- (a) the lens measured, the floor mapped ----------------------------------------------


def test_the_lens_is_measured_on_15_shots(fit, optics):
    true = optics.setup.lens
    assert fit.views == 15 and fit.images == 15 and fit.size == (1280, 960)
    assert fit.rms < 0.1  # pixels: the corners are found to ~0.05 px
    assert fit.reach > MIN_REACH  # the shots reach far enough towards the frame's corners
    fx, cx, fy, cy = fit.matrix[0], fit.matrix[2], fit.matrix[4], fit.matrix[5]
    assert fx == pytest.approx(true.fx, rel=0.003) and fy == pytest.approx(true.fy, rel=0.003)
    assert math.dist((cx, cy), (true.cx, true.cy)) < 3
    assert fit.distortion[0] == pytest.approx(true.k1, abs=0.01)
    assert np.abs(fit.distortion[2:4]).max() < 0.001  # no tangential distortion made up
    # the rays: every pixel's undistorted direction as the true lens's, within a few
    # hundredths of a pixel's angle… once a homography (what a calibration fits) absorbs
    # the focal length's and the principal point's small errors
    v, u = np.mgrid[0:960:16, 0:1280:16].astype(float)
    xt, yt = true.normalized(u.ravel(), v.ravel())
    iu, iv = undistort(fit.matrix, fit.distortion, u.ravel(), v.ravel())
    ours = np.column_stack([(iu - cx) / fx, (iv - cy) / fy])
    h, _ = cv2.findHomography(ours, np.column_stack([xt, yt]), 0)
    mapped = np.column_stack([ours, np.ones(len(ours))]) @ h.T
    miss = np.hypot(*(mapped[:, :2] / mapped[:, 2:] - np.column_stack([xt, yt])).T) * true.fx
    assert np.median(miss) < 0.1 and miss.max() < 1.0  # px; the worst at the frame's corners


def test_with_the_lens_marked_points_fit_and_the_whole_floor_maps_back_within_a_mm(fit, optics):
    points = optics.clicked(8, 0.3, rng=np.random.default_rng(0))
    with pytest.raises(InputError, match=r"misses a marked point by 1\d\.\d px"):
        calibrated(FLOOR, points, height=optics.height, nadir=optics.nadir)  # no lens
    camera, worst = lens_camera(optics, fit, points)
    assert worst < 0.5  # undistorted pixels
    grid, corners = floor_errors(optics, camera)
    # eight points marked to ±0.3 px fix the homography to about a millimetre at the
    # floor's far corners, lens or no lens …
    assert np.median(grid) < 0.0005 and grid.max() < 0.0012 and corners.max() < 0.0012
    # … and the lens itself, with exactly marked points, maps every pixel within 0.5 mm
    exact, _ = lens_camera(optics, fit, optics.clicked(60, 0.0, rng=np.random.default_rng(0)))
    grid, corners = floor_errors(optics, exact)
    assert grid.max() < 0.0005 and corners.max() < 0.0005


# -- (b) robots found through the distorted lens -------------------------------------------


def test_robots_anywhere_through_the_distorted_lens_are_found_within_2_mm(fit, optics):
    camera, _ = lens_camera(optics, fit, optics.clicked(8, 0.3, rng=np.random.default_rng(0)))
    rows, cols = NAVLAB.shape
    free = [tuple(int(i) for i in c) for c in np.argwhere(NAVLAB == FREE)]
    edge = [c for c in free if c[0] in (0, rows - 1) or c[1] in (0, cols - 1)]
    cells = [c for c in free if c[0] % 3 == 0 and c[1] % 3 == 0]  # 30 cm apart
    cells += [c for c in edge if (c[0] + c[1]) % 3 == 1 and c not in cells]
    rnd = np.random.default_rng(5)
    order = rnd.permutation(len(cells))
    empty = optics.empty()
    errors, missed = [], 0
    for batch in np.array_split(order, math.ceil(len(cells) / 12)):
        robots = [Seen(*centre(cells[i]), float(rnd.uniform(-math.pi, math.pi))) for i in batch]
        found = poses(optics.frame(robots), empty, camera)
        for robot in robots:
            near = [math.dist(p[:2], (robot.x, robot.y)) for p in found]
            if not near or min(near) > 0.02:
                missed += 1
            else:
                errors.append(min(near))
    assert len(cells) >= 70 and sum(c in edge for c in cells) >= 20
    assert missed == 0
    rms = math.sqrt(float(np.mean(np.square(errors))))
    assert rms <= 0.002 and max(errors) <= 0.006, (rms, max(errors))


# -- (c) too few boards ----------------------------------------------------------------------


def test_too_few_boards_is_one_line(shots):
    empty = np.full_like(shots[0], 128)  # a blank wall (the empty floor takes seconds to refuse)
    with pytest.raises(InputError) as caught:
        calibrate_lens([*shots[:3], empty, empty], PATTERN, SQUARE)
    said = str(caught.value)
    assert "\n" not in said
    assert said.startswith("the checkerboard (9 × 6 inner corners) was found in 3 of 5 images")
    assert "filling the frame's corners" in said
    with pytest.raises(InputError, match="found in none of the 2 images: is that its pattern"):
        calibrate_lens([empty, empty], PATTERN, SQUARE)
    with pytest.raises(InputError, match="one camera's images are all of one size"):
        calibrate_lens([shots[0], shots[1][:480]], PATTERN, SQUARE)


def test_shots_that_miss_the_frames_corners_are_warned_of():
    size, principal = (1280, 960), (639.5, 479.5)
    everywhere = np.array([(0, 0), (1279, 0), (1279, 959), (0, 959), (900, 300)], dtype=float)
    assert reach(everywhere, principal, size) == pytest.approx(1.0)
    middle = everywhere * 0.5 + np.array(principal) * 0.5  # half-way to each corner
    assert reach(middle, principal, size) == pytest.approx(0.5)
    assert reach(middle[:3], principal, size) == 0  # a quadrant without a corner found
    fit = LensFit(K, MODELS[5], 0.03, 15, 15, size, 0.45)
    text = lens_text(fit, "15 images", PATTERN, SQUARE)
    assert "# the corners found reach 45 % of the way to the frame's corners" in text
    assert "# warning: under 70 %: nearer the frame's corners the distortion is a guess" in text
    assert "warning" not in lens_text(replace(fit, reach=0.8), "15 images", PATTERN, SQUARE)


# -- (d) the launch file's keys -------------------------------------------------------------

GOOD_K = "[1124.5, 0.0, 638.4, 0.0, 1124.5, 479.0, 0.0, 0.0, 1.0]"
GOOD_D = "[-0.15, 0.05, 0.0, 0.0, 0.0]"


def launch_text(extra: str) -> str:
    robot = '[[robot]]\nid = "obs1"\nrole = "observer"\nstart = [4, 3]\n'
    return f'map = "{ROOT / "maps" / "navlab.txt"}"\n[camera_gps]\n{extra}\n{robot}'


def keys(matrix: str | None = GOOD_K, distortion: str | None = GOOD_D) -> str:
    """The lens keys' lines (None: that key left out)."""
    lines = [] if matrix is None else [f"lens_matrix = {matrix}"]
    return "\n".join(lines + ([] if distortion is None else [f"distortion = {distortion}"]))


def test_a_launch_files_lens_loads_and_reaches_the_camera(tmp_path, fit, optics):
    points = optics.clicked(8, 0.3, rng=np.random.default_rng(0))
    lines = [
        f"lens_matrix = {list(fit.matrix)}",
        f"distortion = {list(fit.distortion)}",
        f"height = {optics.height}",
        f"nadir = {list(optics.nadir)}",
        f"points = {[list(p) for p in points]}",
    ]
    path = tmp_path / "lens.toml"
    path.write_text(launch_text("\n".join(lines)), encoding="utf-8")
    config = load(path)
    setup = config.camera_gps
    assert (setup.lens_matrix, setup.distortion) == (fit.matrix, fit.distortion)
    camera = setup.camera(config.floor)
    assert camera.lens_matrix == fit.matrix and camera.distortion == fit.distortion
    expected, _ = lens_camera(optics, fit, points)
    assert camera.homography == pytest.approx(expected.homography)
    config.write_json(tmp_path / "run.json")  # what every process reads
    again = LaunchConfig.read_json(tmp_path / "run.json").camera_gps
    assert (again.lens_matrix, again.distortion) == (fit.matrix, fit.distortion)
    # without points: the ideal pinhole's homography, through the lens
    path.write_text(launch_text(keys(distortion="[-0.1, 0.01, 0, 0]")), encoding="utf-8")
    assert load(path).camera_gps.camera(config.floor).distortion == (-0.1, 0.01, 0.0, 0.0)


COUNTS = "4, 5, 8 or 12 coefficients, k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4]]], got 3"
MISTYPED = "[[0, 0, 0, 0], [500, 0, 0, 1], [500, 500, 1, 1], [0, 500, 1, 0], [240, 290, 0.5, 0.5]]"
BAD_LENS = [
    (keys(distortion=None), "lens_matrix needs distortion too"),
    (keys(matrix=None), "distortion needs lens_matrix too"),
    (keys("[1124.5, 0, 638.4, 0, 1124.5, 479]"), "lens_matrix must be 9 numbers"),
    (keys("1124.5"), "lens_matrix must be a list of numbers"),
    (keys('[1124.5, 0, 638.4, 0, 1124.5, 479, 0, 0, "1"]'), "must be a list of numbers"),
    (keys("[nan, 0, 638.4, 0, 1124.5, 479, 0, 0, 1]"), "lens_matrix holds a number that is not"),
    (keys("[0, 0, 638.4, 0, 1124.5, 479, 0, 0, 1]"), "fx, fy must be > 0 pixels, got 0, 1124.5"),
    (keys("[1124.5, 0, 638.4, 0, -3, 479, 0, 0, 1]"), "must be > 0 pixels, got 1124.5, -3"),
    (keys("[1124.5, 2, 638.4, 0, 1124.5, 479, 0, 0, 1]"), "(OpenCV's camera matrix: no skew)"),
    (keys(distortion="[-0.15, 0.05, 0.0]"), f"distortion must be OpenCV's {COUNTS}"),
    (keys(distortion="[-0.15, 0.05, 0, 0, 0, 0]"), "coefficients, k1 k2 p1 p2"),
    (keys(distortion="[-0.15, inf, 0, 0, 0]"), "distortion holds a number that is not finite"),
    (keys(distortion="[-0.15, true, 0, 0, 0]"), "distortion must be a list of numbers"),
    (keys() + f"\npoints = {MISTYPED}", "camera_points: the best homography misses a marked"),
]


@pytest.mark.parametrize(("extra", "message"), BAD_LENS, ids=range(len(BAD_LENS)))
def test_each_bad_lens_key_is_one_clear_line(tmp_path, extra, message):
    path = tmp_path / "bad.toml"
    path.write_text(launch_text(extra), encoding="utf-8")
    with pytest.raises(InputError) as caught:
        load(path)
    said = str(caught.value)
    assert "\n" not in said and said.startswith(f"{path}: [camera_gps] ") and message in said


# -- (e) the command -------------------------------------------------------------------------


def test_seeingeye_camera_lens_prints_the_keys_to_paste(tmp_path, shots, fit, capsys):
    for i, image in enumerate(shots):
        cv2.imwrite(str(tmp_path / f"shot{i:02d}.png"), image)
    out = tmp_path / "lens.toml"
    code = cli.main(["camera", "lens", "--images", str(tmp_path / "*.png"), "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0
    assert "the board found in 15 of 15 images: RMS reprojection error 0.0" in printed
    assert "lens_matrix = [" in printed and "distortion = [" in printed
    keys = tomllib.loads(out.read_text(encoding="utf-8"))
    assert set(keys) == {"lens_matrix", "distortion"}
    assert keys["lens_matrix"] == pytest.approx(list(fit.matrix), rel=1e-6)
    assert keys["distortion"] == pytest.approx(list(fit.distortion), rel=1e-4, abs=1e-9)
    path = tmp_path / "launch.toml"  # and they paste into [camera_gps] as they are
    path.write_text(launch_text(out.read_text(encoding="utf-8")), encoding="utf-8")
    assert load(path).camera_gps.lens_matrix == tuple(keys["lens_matrix"])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--images", "/nonexistent/*.png"], "--images /nonexistent/*.png: no file matches"),
        (["--video", "/nonexistent.mp4"], "--video /nonexistent.mp4: no such video file"),
        (["--images", "SHOT", "--pattern", "9"], "--pattern '9': expected the board's inner"),
        ([], "camera lens: give the checkerboard shots, --images GLOB or --video PATH"),
        (["--images", "SHOT"], "was found in 1 of 1 images (at least 5 needed)"),
    ],
)
def test_seeingeye_camera_lens_refuses_bad_input_in_one_line(
    tmp_path, shots, capsys, args, message
):
    shot = tmp_path / "shot.png"
    cv2.imwrite(str(shot), shots[0])
    code = cli.main(["camera", "lens", *(str(shot) if a == "SHOT" else a for a in args)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and message in err, err
