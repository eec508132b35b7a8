"""The independent ceiling camera (sim/optics.py): its geometry against OpenCV's, light discs'
areas and centroids, checkerboards OpenCV finds where they are, and every named condition's
LEDs in view."""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache

import cv2
import numpy as np
import pytest
from conftest import MAPS, grid
from scipy.special import erf

from base.camera import calibrated
from base.epuck import LED_HEIGHT, LED_RING, front_leds
from base.floor import CELL, centre
from base.mapfile import read_map
from sim.camera import Seen
from sim.optics import (
    BODY_TOP,
    CONDITIONS,
    Condition,
    Imaging,
    Lens,
    Light,
    Mount,
    Optics,
    Pinhole,
    fitted,
    floor_size,
    imaged,
    pixel_grid,
    strip_corners,
)

NAVLAB = read_map(MAPS / "navlab.txt")
FLOOR = floor_size(NAVLAB)
DISTORTIONS = {
    "none": (0.0, 0.0, 0.0, 0.0, 0.0),
    "radial": (-0.15, 0.05, 0.0, 0.0, 0.0),
    "full": (-0.2, 0.08, 0.001, -0.0015, -0.01),
}
ROBOTS = [
    Seen(*centre((0, 0)), 0.3),
    Seen(*centre((19, 26)), -2.0),
    Seen(*centre((0, 26)), 2.6, leds=(True, False, True)),
    Seen(*centre((19, 0)), -0.8),
    Seen(*centre((5, 12)), 1.2),
    Seen(*centre((5, 13)), math.pi),
    Seen(*centre((13, 4)), -1.7),
]


def askew(distortion: tuple[float, ...] = DISTORTIONS["none"]) -> Pinhole:
    """A camera turned, tilted and off the floor's centre, its principal point off centre."""
    mount = Mount(1.06, 1.31, 2.5, tilt=1.0, yaw=1.0, roll=1.5)
    return Pinhole(fitted(FLOOR, mount, principal=(32, -24), distortion=distortion), mount)


@lru_cache(maxsize=3)  # each holds a few full-frame arrays
def optics(name: str) -> Optics:
    return Optics(NAVLAB, CONDITIONS[name].setup(NAVLAB), seed=7)


def on_floor(rng: np.random.Generator, n: int, z: float) -> np.ndarray:
    return np.column_stack(
        [rng.uniform(0, FLOOR[0], n), rng.uniform(0, FLOOR[1], n), np.full(n, z)]
    )


# -- geometry


@pytest.mark.parametrize("distortion", DISTORTIONS.values(), ids=DISTORTIONS)
def test_project_agrees_with_opencv(distortion):
    camera = askew(distortion)
    rng = np.random.default_rng(1)
    points = np.column_stack(
        [rng.uniform(-0.2, 2.2, 400), rng.uniform(-0.2, 2.9, 400), rng.uniform(0, 0.6, 400)]
    )
    theirs, _ = cv2.projectPoints(
        points, camera.rvec, camera.tvec, camera.lens.matrix, camera.lens.distortion
    )
    assert np.abs(camera.project(points) - theirs.reshape(-1, 2)).max() < 1e-6


def test_a_camera_looking_straight_down_sees_u_along_y_and_v_along_x():
    camera = Pinhole(Lens(1000.0, 1000.0, 640.0, 480.0), Mount(1.0, 1.35, 2.5))
    seen = camera.project(
        np.array([(1.0, 1.35, 0.0), (1.0, 1.45, 0.0), (1.1, 1.35, 0.0), (1.0, 1.35, 0.5)])
    )
    expected = [(640, 480), (640 + 1000 * 0.1 / 2.5, 480), (640, 480 + 40), (640, 480)]
    assert seen == pytest.approx(np.array(expected), abs=1e-9)
    rotation = camera.mount.rotation
    assert rotation @ rotation.T == pytest.approx(np.eye(3), abs=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0)


def test_tilt_swings_the_view_along_x_and_yaw_turns_it_about_the_vertical():
    lens = Lens(1000.0, 1000.0, 640.0, 480.0)
    tilted = Pinhole(lens, Mount(1.0, 1.35, 2.5, tilt=10.0))
    x, y, _ = tilted.floor_at(np.array([640.0]), np.array([480.0]))[0]
    assert abs(x - 1.0) == pytest.approx(2.5 * math.tan(math.radians(10.0)))
    assert y == pytest.approx(1.35)
    turned = Pinhole(lens, Mount(1.0, 1.35, 2.5, yaw=30.0))
    (u0, v0), (u1, v1) = turned.project(np.array([(1.0, 1.35, 0.0), (1.0, 1.45, 0.0)]))
    assert abs(math.degrees(math.atan2(v1 - v0, u1 - u0))) == pytest.approx(30.0)
    assert math.hypot(u1 - u0, v1 - v0) == pytest.approx(40.0)


@pytest.mark.parametrize("z", [0.0, LED_HEIGHT])
@pytest.mark.parametrize("distortion", DISTORTIONS.values(), ids=DISTORTIONS)
def test_floor_at_and_ray_undo_project(distortion, z):
    camera = askew(distortion)
    points = on_floor(np.random.default_rng(2), 400, z)
    uv = camera.project(points)
    back = camera.floor_at(uv[:, 0], uv[:, 1], z)
    assert np.abs(back - points).max() < 1e-6
    towards = points - camera.mount.centre
    towards /= np.linalg.norm(towards, axis=1, keepdims=True)
    assert np.abs(camera.ray(uv[:, 0], uv[:, 1]) - towards).max() < 1e-9


def test_the_interpolated_pixel_grid_of_a_distorted_lens_is_within_1e_4_px():
    lens = askew(DISTORTIONS["full"]).lens
    xn, yn = pixel_grid(lens)
    rng = np.random.default_rng(3)
    u, v = rng.integers(0, lens.width, 3000), rng.integers(0, lens.height, 3000)
    ex, ey = lens.normalized(u.astype(float), v.astype(float))
    assert np.abs(xn[v, u] - ex).max() * lens.fx < 1e-4
    assert np.abs(yn[v, u] - ey).max() * lens.fy < 1e-4


def test_the_default_lens_fits_the_floor_in_the_frame_with_a_small_margin():
    for name in ("nominal", "askew", "principal", "everything"):
        camera = CONDITIONS[name].setup(NAVLAB).camera
        corners = [(x, y, z) for x in (0, FLOOR[0]) for y in (0, FLOOR[1]) for z in (0, BODY_TOP)]
        uv = camera.project(np.array(corners))
        assert uv.min() >= 19.9
        assert (uv.max(axis=0) <= (1279 - 19.9, 959 - 19.9)).all()
        assert (
            min(1279 - uv[:, 0].max(), uv[:, 0].min(), 959 - uv[:, 1].max(), uv[:, 1].min()) < 20.1
        )


# -- light


def _centroid(v0: int, u0: int, patch: np.ndarray) -> tuple[float, float, float]:
    v, u = np.indices(patch.shape)
    total = float(patch.sum())
    return u0 + (u * patch).sum() / total, v0 + (v * patch).sum() / total, total


def _image_area(camera: Pinhole, x: float, y: float, z: float, radius: float) -> float:
    """The area (px²) of a disc's image: the shoelace formula over its projected rim."""
    a = np.linspace(0, 2 * math.pi, 720, endpoint=False)
    rim = np.column_stack([x + radius * np.cos(a), y + radius * np.sin(a), np.full_like(a, z)])
    u, v = camera.project(rim).T
    return 0.5 * abs(float(np.dot(u, np.roll(v, 1)) - np.dot(v, np.roll(u, 1))))


SHARP = Imaging(psf=0.8, glow=0.0)  # a PSF, nothing else


@pytest.mark.parametrize("distortion", ["none", "radial"])
def test_an_led_disc_lies_where_its_centre_projects_and_covers_its_image_area(distortion):
    camera = askew(DISTORTIONS[distortion])
    points = on_floor(np.random.default_rng(4), 60, LED_HEIGHT)
    for imaging in (SHARP, Imaging(psf=0.0, glow=0.0)):
        made = imaged(camera, [Light(x, y, z, 100.0) for x, y, z in points], imaging)
        assert len(made) == len(points)
        for (x, y, z), (v0, u0, patch) in zip(points, made, strict=True):
            u, v, total = _centroid(v0, u0, patch)
            assert total / 100.0 == pytest.approx(_image_area(camera, x, y, z, 0.001), rel=1e-3)
            if imaging.psf:  # unblurred, a sub-pixel disc's pixels cannot place it
                assert math.dist((u, v), camera.project(np.array([(x, y, z)]))[0]) < 0.01


def test_an_led_image_is_the_disc_blurred_and_integrated_over_each_pixel():
    """Against brute force: 40 000 points on the disc, projected, each spread by the
    Gaussian's exact pixel integrals (scipy's erf)."""
    camera = askew(DISTORTIONS["radial"])
    x, y, radius = 0.23, 2.41, 0.001
    ((v0, u0, patch),) = imaged(camera, [Light(x, y, LED_HEIGHT, 100.0, radius)], SHARP)
    side = (np.arange(200) + 0.5) / 100 - 1
    px, py = np.meshgrid(side, side)
    inside = px**2 + py**2 <= 1
    disc = np.column_stack(
        [x + radius * px[inside], y + radius * py[inside], np.full(inside.sum(), LED_HEIGHT)]
    )
    u, v = camera.project(disc).T
    light = 100.0 * _image_area(camera, x, y, LED_HEIGHT, radius) / len(disc)

    def response(centres: np.ndarray, at: np.ndarray) -> np.ndarray:
        s = SHARP.psf * math.sqrt(2)
        d = centres[:, None] - at[None, :]
        return 0.5 * (erf((d + 0.5) / s) - erf((d - 0.5) / s))

    rows = response(v0 + np.arange(patch.shape[0]), v)
    cols = response(u0 + np.arange(patch.shape[1]), u)
    expected = light * rows @ cols.T
    assert np.abs(patch - expected).max() < 1e-3 * expected.max()


def test_a_motion_smear_keeps_the_light_and_its_centre_and_widens_it_along_the_motion():
    camera = askew()
    x, y, heading, smear = 1.03, 0.71, 0.4, 0.005
    lights = [Light(x, y, LED_HEIGHT, 100.0), Light(x, y, LED_HEIGHT, 100.0, 0.001, smear, heading)]
    still, moving = imaged(camera, lights, SHARP)
    u0, v0, light0 = _centroid(*still)
    u1, v1, light1 = _centroid(*moving)
    assert light1 == pytest.approx(light0, rel=1e-3)
    assert math.dist((u0, v0), (u1, v1)) < 0.01
    ends = camera.project(
        np.array([(x + s * math.cos(heading), y + s * math.sin(heading), LED_HEIGHT)
                  for s in (-smear / 2, smear / 2)])
    )  # fmt: skip
    path = ends[1] - ends[0]
    length = float(np.linalg.norm(path))
    along = path / length

    def spread_along(v_0: int, u_0: int, patch: np.ndarray, u: float, v: float) -> float:
        vv, uu = np.indices(patch.shape)
        d = (uu + u_0 - u) * along[0] + (vv + v_0 - v) * along[1]
        return float((patch * d * d).sum() / patch.sum())

    widening = spread_along(*moving, u1, v1) - spread_along(*still, u0, v0)
    assert widening == pytest.approx(length**2 / 12, rel=0.03)  # a uniform sweep's variance


def test_the_glow_takes_its_share_of_the_light_far_out_and_keeps_the_total():
    camera = askew()
    light = [Light(1.4, 1.1, LED_HEIGHT, 100.0)]
    ((_, _, sharp),) = imaged(camera, light, SHARP)
    glowing = Imaging(psf=0.8, glow=0.2, glow_sigma=5.0)
    ((_, _, glow),) = imaged(camera, light, glowing)
    assert glow.sum() == pytest.approx(sharp.sum(), rel=1e-4)
    assert glow.max() == pytest.approx(0.8 * sharp.max(), rel=0.02)
    middle = glow.shape[0] // 2
    ring = glow[middle, middle + 8]  # 8 px out: the glow's Gaussian alone
    expected = 0.2 * sharp.sum() / (2 * math.pi * 25) * math.exp(-64 / 50)
    assert ring == pytest.approx(expected, rel=0.1)


# -- frames


def test_the_empty_floor_is_light_on_free_cells_and_dark_on_the_strips():
    for name in ("nominal", "distorted"):
        o = optics(name)
        empty = o.empty()
        assert empty.shape == (960, 1280) and empty.dtype == np.uint8
        cells = np.argwhere(np.ones_like(NAVLAB, dtype=bool))
        floor = np.column_stack([(cells + 0.5) * CELL, np.zeros(len(cells))])
        u, v = np.rint(o.camera.project(floor)).astype(int).T
        seen = cv2.GaussianBlur(empty, (5, 5), 0)[v, u]
        free = NAVLAB[cells[:, 0], cells[:, 1]] == 0
        assert seen[free].min() > 150
        assert seen[~free].max() < 50


def test_vignetting_falls_as_the_fourth_power_of_the_off_axis_angle():
    condition = Condition(imaging=Imaging(vignetting=1.0, noise=0.0, psf=0.0))
    o = Optics(NAVLAB, condition.setup(NAVLAB))
    empty = o.empty().astype(float)
    cells = np.argwhere(NAVLAB == 0)
    floor = np.column_stack([(cells + 0.5) * CELL, np.zeros(len(cells))])
    u, v = np.rint(o.camera.project(floor)).astype(int).T
    seen = o.camera.floor_at(u.astype(float), v.astype(float))  # what those pixels see
    towards = seen - o.setup.mount.centre
    axis = o.setup.mount.rotation[2]  # the optical axis in world coordinates
    cos = towards @ axis / np.linalg.norm(towards, axis=1)
    assert np.abs(empty[v, u] - 200.0 * cos**4).max() <= 0.51  # rounding to 8 bits
    assert (cos**4).min() < 0.6  # the corners are far off axis


def test_noise_is_fresh_every_frame_with_its_gaussian_and_shot_parts():
    o = optics("noisy")  # σ = 5, shot 0.02 grey level² per grey level
    a, b = o.empty().astype(float), o.empty().astype(float)
    cells = np.argwhere(NAVLAB == 0)
    floor = np.column_stack([(cells + 0.5) * CELL, np.zeros(len(cells))])
    u, v = np.rint(o.camera.project(floor)).astype(int).T
    difference = a - b
    patches = [difference[vv - 8 : vv + 8, uu - 8 : uu + 8] for uu, vv in zip(u, v, strict=True)]
    level = float(np.median(a[v, u]))  # the floor's brightness, vignetted
    expected = math.sqrt(2 * (25 + 0.02 * level + 1 / 12))
    assert float(np.std(np.concatenate([p.ravel() for p in patches]))) == pytest.approx(
        expected, rel=0.05
    )


def test_reflections_are_bright_spots_at_random_floor_points():
    o = optics("reflections")
    empty = o.empty()
    counts = []
    for _ in range(3):
        rise = cv2.subtract(o.frame([]), empty)
        counts.append(cv2.connectedComponents((rise > 60).astype(np.uint8))[0] - 1)
    assert counts == [3, 3, 3]
    quiet = optics("nominal")
    assert (cv2.subtract(quiet.frame([]), quiet.empty()) > 60).sum() == 0


def _leds(robot: Seen) -> list[tuple[float, float]]:
    leds = front_leds(robot.x, robot.y, robot.theta, LED_RING)
    return [p for p, on in zip(leds, robot.leds, strict=True) if on]


def _inside_body(camera: Pinhole, robot: Seen, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Pixels whose rays pass through the robot's body (a cylinder of 35 mm up to 5 cm),
    3 mm inside its wall: the closest approach of each ray to the axis between the heights."""
    d = camera.ray(u, v)
    lens = camera.mount.centre
    low, high = (BODY_TOP - lens[2]) / d[:, 2], -lens[2] / d[:, 2]
    off = lens[:2] - (robot.x, robot.y)
    s = np.clip(-(d[:, :2] @ off) / (d[:, :2] ** 2).sum(axis=1), low, high)
    return np.hypot(*(off[:, None] + s * d[:, :2].T)) < 0.032


@pytest.mark.parametrize("name", CONDITIONS)
def test_every_condition_shows_every_lit_led_against_its_surroundings(name):
    o = optics(name)
    frame = o.frame(ROBOTS)
    assert frame.shape == (960, 1280) and frame.dtype == np.uint8
    smooth = cv2.GaussianBlur(frame.astype(np.float32), (3, 3), 0)
    for robot in ROBOTS:
        for x, y in _leds(robot):
            pu, pv = o.camera.project(np.array([(x, y, LED_HEIGHT)]))[0]
            v, u = np.mgrid[round(pv) - 6 : round(pv) + 7, round(pu) - 6 : round(pu) + 7]
            seen = smooth[v, u]
            near = (u - pu) ** 2 + (v - pv) ** 2
            peak = seen[near <= 2.0**2].max()
            around = near <= 5.0**2  # and on the body: a dim LED outshines only that
            body = _inside_body(o.camera, robot, u[around].astype(float), v[around].astype(float))
            assert peak >= seen[around][body].max(), "no local peak there"
            inward = (robot.x + (x - robot.x) * 0.6, robot.y + (y - robot.y) * 0.6, BODY_TOP)
            bu, bv = np.rint(o.camera.project(np.array([inward]))[0]).astype(int)
            assert peak - smooth[bv, bu] > 40, (robot, x, y)  # far above the dark top


def _still(name: str) -> Optics:
    setup = CONDITIONS[name].setup(NAVLAB)
    return Optics(NAVLAB, replace(setup, imaging=replace(setup.imaging, noise=0.0, shot=0.0)))


def test_a_dim_led_outshines_the_body_by_no_more_than_the_floor_does():
    o = _still("dim")
    off = [replace(robot, leds=(False, False, False)) for robot in ROBOTS]
    rise = o.frame(ROBOTS).astype(float) - o.frame(off).astype(float)
    im = o.setup.imaging
    for robot in ROBOTS:
        for x, y in _leds(robot):
            pu, pv = np.rint(o.camera.project(np.array([(x, y, LED_HEIGHT)]))[0]).astype(int)
            top = rise[pv - 2 : pv + 3, pu - 2 : pu + 3].max()
            assert 0.6 * (im.floor - im.body) < top <= im.floor - im.body + 1


def test_saturated_leds_clip_at_255():
    o = optics("saturated")
    frame = o.frame(ROBOTS[4:5])
    (x, y), *_ = _leds(ROBOTS[4])
    pu, pv = np.rint(o.camera.project(np.array([(x, y, LED_HEIGHT)]))[0]).astype(int)
    assert (frame[pv - 1 : pv + 2, pu - 1 : pu + 2] == 255).all()


# -- calibration material


def test_clicked_points_are_floor_and_strip_corners_that_a_homography_fits():
    for name in ("nominal", "askew"):
        o = optics(name)
        points = o.clicked(8, 0.3, np.random.default_rng(6))
        assert len(points) == 8
        assert [p[2:] for p in points[:4]] == [(0, 0), (2.0, 0), (2.0, 2.7), (0, 2.7)]
        corners = {(round(x / CELL), round(y / CELL)) for _, _, x, y in points[4:]}
        assert corners <= set(strip_corners(NAVLAB))
        _, worst = calibrated(FLOOR, points, height=o.height, nadir=o.nadir)
        assert worst < 1.0


def test_strip_corners_are_the_corners_of_the_black_regions():
    assert sorted(strip_corners(grid("...\n.#.\n..."))) == [(1, 1), (1, 2), (2, 1), (2, 2)]
    ell = strip_corners(grid("#..\n##.\n..."))
    assert len(ell) == 6 and (1, 1) in ell  # five convex corners and the inner one


@pytest.mark.parametrize("name", ["nominal", "distorted"])
def test_opencv_finds_the_checkerboard_where_it_is(name):
    o = optics(name)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)
    for seed in range(2):
        board = o.checkerboard(rng=np.random.default_rng(seed))
        assert board.image.shape == (960, 1280) and board.image.dtype == np.uint8
        found, corners = cv2.findChessboardCorners(board.image, (9, 6))
        assert found
        corners = cv2.cornerSubPix(board.image, corners, (5, 5), (-1, -1), criteria)
        corners = corners.reshape(-1, 2)
        d = np.linalg.norm(corners[:, None, :] - board.corners[None, :, :], axis=2)
        assert d.min(axis=1).max() < 0.5
        assert len(set(d.argmin(axis=1))) == 54  # one found corner for each true one
