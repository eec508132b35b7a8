"""`seeingeye camera calibrate`: the floor points proposed from one empty-floor frame, the
[camera_gps] table it writes, and its refusals (camera_gps/calibration.py,
seeingeye/commands/camera.py)."""

from __future__ import annotations

import math
import re
import shutil
import tomllib
from pathlib import Path

import cv2
import numpy as np
import pytest
from conftest import LAUNCH, MAPS, shipped

from base.camera import Camera
from base.floor import CELL, centre
from base.grid import FREE
from base.launchfile import CameraSetup, load
from base.mapfile import read_map
from camera_gps.detect import obstacle_grid, poses
from camera_gps.lens import LensFit, calibrate_lens
from seeingeye.cli import main
from seeingeye.commands.lens import lens_text
from sim.camera import Renderer, Seen
from sim.optics import CONDITIONS, Optics, spread_board_poses

PAD = 12  # cells of dark surround rendered around the arena


def askew(truth: np.ndarray, turn: float, zoom: float, mirror: bool = False) -> Camera:
    """A camera as a person mounts one (tests/test_camera.py's `mounted_askew`, any turn):
    turned `turn` degrees and zoomed about the floor's centre, shifted, slightly tilted (a
    projective term), its lens 6 cm off the floor's centre, 2.4 m up; `mirror`: its image
    flipped, as through a mirror."""
    ideal = Camera((truth.shape[0] * CELL, truth.shape[1] * CELL))
    x0, y0 = ideal.below
    c, s = math.cos(math.radians(turn)) * zoom, math.sin(math.radians(turn)) * zoom
    linear = np.array([[c, -s], [s, c]]) @ np.diag([1.0, -1.0 if mirror else 1.0])
    warp = np.eye(3)
    warp[:2, :2] = linear
    warp[:2, 2] = np.array([x0, y0]) - linear @ [x0, y0] + [0.02, -0.01]
    warp[2, :2] = (0.01, -0.008)  # the tilt
    warp[2, 2] = 1 - 0.01 * x0 + 0.008 * y0  # unchanged at the centre
    matrix = ideal.matrix @ warp
    nadir = (x0 + 0.06, y0 - 0.04)
    return Camera(ideal.floor, 2.4, homography=tuple((matrix / matrix[2, 2]).ravel()), nadir=nadir)


class Arena:
    """The map's floor rendered through a camera (sim/camera.Renderer), ringed by a dark
    surround as a lab's arena is: the Renderer paints the floor beyond the map as floor, so
    the map is rendered ringed by PAD cells of black, through the same camera moved along."""

    def __init__(self, truth: np.ndarray, camera: Camera, seed: int = 4) -> None:
        self.truth, self.camera = truth, camera
        ringed = np.pad(truth, PAD, constant_values=1)
        d = PAD * CELL
        matrix = camera.matrix @ np.array([[1, 0, -d], [0, 1, -d], [0, 0, 1.0]])
        nadir = (camera.below[0] + d, camera.below[1] + d)
        floor = (ringed.shape[0] * CELL, ringed.shape[1] * CELL)
        seen = Camera(floor, camera.height, homography=tuple(matrix.ravel()), nadir=nadir)
        self.renderer = Renderer(seen, ringed, seed=seed)
        self.empty = self.renderer.empty()

    def frame(self, robots: list[Seen]) -> np.ndarray:
        d = PAD * CELL
        return self.renderer.frame([Seen(r.x + d, r.y + d, r.theta, r.leds) for r in robots])


def calibrate(*args: str) -> int:
    return main(["camera", "calibrate", *args])


def table(prefix: Path) -> dict:
    return tomllib.loads(prefix.with_suffix(".toml").read_text(encoding="utf-8"))["camera_gps"]


def fitted_camera(prefix: Path, truth: np.ndarray) -> Camera:
    """The camera a launch file with the written table makes (base.launchfile's own)."""
    t = table(prefix)
    nadir = tuple(t["nadir"]) if "nadir" in t else None
    lens = [tuple(t[k]) if k in t else None for k in ("lens_matrix", "distortion")]
    setup = CameraSetup("", t["height"], nadir, [tuple(p) for p in t["points"]], *lens)
    return setup.camera((truth.shape[0] * CELL, truth.shape[1] * CELL))


def robots_found(arena: Arena, cameras: list[Camera], rnd: np.random.Generator) -> np.ndarray:
    """Each of 6 robots at random free cells, found in one frame through each camera: how far
    from where it is (metres; cameras × robots), every robot found."""
    free = arena.truth == FREE
    cells = np.argwhere(free)[rnd.choice(int(free.sum()), 6, replace=False)]
    robots = [Seen(*centre(tuple(c)), float(rnd.uniform(-math.pi, math.pi))) for c in cells]
    frame = arena.frame(robots)
    errors = []
    for camera in cameras:
        found = poses(frame, arena.empty, camera)
        assert len(found) == len(robots)
        errors.append([min(math.dist(p[:2], (r.x, r.y)) for p in found) for r in robots])
    return np.array(errors)


@pytest.mark.parametrize(
    ("name", "turn", "zoom", "mirror", "within"),
    [
        ("navlab", 2.0, 0.95, False, 0.003),  # as tests/test_camera.py mounts it
        ("navlab", 178.0, 0.9, True, 0.003),  # upside down, through a mirror
        # a quarter turn the other way, the corners reordered: the floor's 2.7 m across the
        # frame's 960 px, 320 px a metre
        ("office", -93.0, 0.7, False, 0.003),
    ],
)
def test_calibrate_proposes_points_that_find_every_robot_as_the_true_camera_does(
    name, turn, zoom, mirror, within, tmp_path, capsys
):
    truth = read_map(MAPS / f"{name}.txt")
    true = askew(truth, turn, zoom, mirror)
    arena = Arena(truth, true)
    shot = tmp_path / ("floor.npy" if mirror else "floor.png")  # a frame saved by numpy too
    np.save(shot, arena.empty) if mirror else cv2.imwrite(str(shot), arena.empty)
    prefix = tmp_path / "cal"
    nadir = f"{true.below[0]},{true.below[1]}"
    code = calibrate(
        "--source", str(shot), "--map", str(MAPS / f"{name}.txt"), "--height", "2.4",
        "--nadir", nadir, "--out", str(prefix),
    )  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0, out
    assert f"the map's, all {truth.size} cells" in out
    assert "[camera_gps]" in out and tomllib.loads(out)["camera_gps"] == table(prefix)
    assert (tmp_path / "cal-check.png").is_file()
    t = table(prefix)
    assert t["height"] == 2.4 and t["nadir"] == pytest.approx(true.below)
    assert len(t["points"]) >= 40
    camera = fitted_camera(prefix, truth)
    # the homography itself: a fraction of a pixel anywhere on the floor
    rows, cols = truth.shape
    x, y = np.meshgrid(np.linspace(0, rows * CELL, 9), np.linspace(0, cols * CELL, 9))
    u, v = camera.project(x.ravel(), y.ravel())
    u0, v0 = true.project(x.ravel(), y.ravel())
    assert np.hypot(u - u0, v - v0).max() < 0.5
    assert (obstacle_grid(arena.empty, camera, truth.shape) == truth).all()
    # robots anywhere: found as through the true camera, to 0.5 mm (a robot by a strip can
    # be a few mm off either way: the LED pipeline's, not the calibration's)
    fitted, ideal = robots_found(arena, [camera, true], np.random.default_rng(5))
    assert np.abs(fitted - ideal).max() < 0.0005
    # every robot, by a strip or not: within 3 mm (the figure)
    (fitted,) = robots_found(arena, [camera], np.random.default_rng(6))
    assert fitted.max() < within


def test_the_proposed_points_are_measured_to_a_fraction_of_a_pixel(askew_navlab):
    from camera_gps.calibration import propose

    arena = askew_navlab[1]
    truth, true = arena.truth, arena.camera
    proposal = propose(arena.empty, truth)
    marks = np.array(proposal.points)
    u, v = true.project(marks[:, 2], marks[:, 3])
    error = np.hypot(marks[:, 0] - u, marks[:, 1] - v)
    # the rendered edges are aliased (each pixel one sample): a few tenths of a pixel each
    assert np.median(error) < 0.5 and error.max() < 1.5
    assert proposal.predicted == len(proposal.points) and proposal.tied == 1


@pytest.fixture(scope="module")
def askew_navlab(tmp_path_factory) -> tuple[Path, Arena]:
    """The navlab floor through tests/test_camera.py's askew camera, as a PNG and rendered."""
    truth = read_map(MAPS / "navlab.txt")
    arena = Arena(truth, askew(truth, 2.0, 0.95))
    path = tmp_path_factory.mktemp("askew") / "floor.png"
    cv2.imwrite(str(path), arena.empty)
    return path, arena


def test_cells_the_floor_has_otherwise_than_the_map_are_named_and_drawn(tmp_path, capsys):
    truth = read_map(MAPS / "navlab.txt")
    floor = truth.copy()
    floor[10, 3] = 1  # a strip laid where the map has none
    floor[15, 21] = 0  # and a gap in one
    arena = Arena(floor, askew(truth, 2.0, 0.95))
    source = _image(tmp_path, "floor.png", arena.empty)
    prefix = tmp_path / "cal"
    assert calibrate("--source", source, "--map", "navlab.txt", "--out", str(prefix)) == 0
    out = capsys.readouterr().out
    assert "2 of 540 cells differ from the map: ⟨11, 4⟩, ⟨16, 22⟩" in out
    check = cv2.imread(str(tmp_path / "cal-check.png"))
    red = (check[:, :, 2] > 200) & (check[:, :, 1] < 60) & (check[:, :, 0] < 60)
    camera = fitted_camera(prefix, truth)
    for r, c in ((10, 3), (15, 21)):  # each outlined in red: red pixels along its border
        u, v = camera.project(np.array([r, r + 1]) * CELL, np.array([c, c + 1]) * CELL)
        box = red[int(min(v)) - 3 : int(max(v)) + 4, int(min(u)) - 3 : int(max(u)) + 4]
        assert box.sum() > 100
    assert red.sum() < 2000  # and nothing else


def _image(tmp_path: Path, name: str, image: np.ndarray) -> str:
    path = tmp_path / name
    cv2.imwrite(str(path), image)
    return str(path)


@pytest.mark.parametrize(
    ("what", "says"),
    [
        ("black", "no floor found"),
        ("grey", "runs off the frame's edge"),
        ("missing", "no such image file"),
        ("video", "no such video file"),
        ("misnamed", "expected device:N, video:PATH or MODULE:FACTORY"),
        ("another map", "the floor seen is not this map's (20 × 13 cells)"),
    ],
)
def test_a_source_that_shows_no_floor_of_the_map_is_one_line_and_status_2(
    what, says, askew_navlab, tmp_path, capsys
):
    navlab = MAPS / "navlab.txt"
    source, floor = {
        "black": lambda: (_image(tmp_path, "black.png", np.zeros((960, 1280), np.uint8)), navlab),
        "grey": lambda: (_image(tmp_path, "grey.png", np.full((960, 1280), 128, np.uint8)), navlab),
        "missing": lambda: (str(tmp_path / "nowhere.png"), navlab),
        "video": lambda: (f"video:{tmp_path / 'nowhere.avi'}", navlab),
        "misnamed": lambda: ("webcam", navlab),
        "another map": lambda: (str(askew_navlab[0]), MAPS / "navlab-half.txt"),
    }[what]()
    code = calibrate("--source", source, "--map", str(floor), "--out", str(tmp_path / "cal"))
    err = capsys.readouterr().err
    assert code == 2
    assert says in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "cal.toml").exists()


def _clicks(camera: Camera, truth: np.ndarray, rnd: np.random.Generator) -> list[str]:
    """Lines of a clicks file: floor corners and strip corners clicked to ±0.3 px, half of
    them written as metres, half as map corners ⟨k, j⟩."""
    rows, cols = truth.shape
    spots = [(0, 0), (rows, 0), (0, cols), (rows, cols), (6, 8), (12, 12), (14, 21), (3, 19)]
    lines = ["# u v x y, or u v <k, j>"]
    for i, (r, c) in enumerate(spots):
        u, v = camera.project(r * CELL, c * CELL)
        u, v = float(u) + rnd.uniform(-0.3, 0.3), float(v) + rnd.uniform(-0.3, 0.3)
        floor = f"{r * CELL:g} {c * CELL:g}" if i % 2 else f"<{r + 1}, {c + 1}>"
        lines.append(f"{u:.2f} {v:.2f} {floor}")
    return lines


def test_clicked_points_calibrate_and_a_mistyped_one_is_refused_with_calibrateds_message(
    askew_navlab, tmp_path, capsys
):
    path, arena = askew_navlab
    truth, true, shot = arena.truth, arena.camera, str(path)
    lines = _clicks(true, truth, np.random.default_rng(5))
    clicks = tmp_path / "clicks.txt"
    clicks.write_text("\n".join(lines) + "\n", encoding="utf-8")
    prefix = tmp_path / "cal"
    base = ("--source", shot, "--map", str(MAPS / "navlab.txt"), "--out", str(prefix))
    assert calibrate(*base, "--height", "2.4", "--clicks", str(clicks)) == 0
    assert "8 points from" in capsys.readouterr().out
    camera = fitted_camera(prefix, truth)
    assert (obstacle_grid(arena.empty, camera, truth.shape) == truth).all()

    u, v, floor = lines[5].split(" ", 2)  # a digit typed wrong: 40 px off
    lines[5] = f"{float(u) + 40:.2f} {v} {floor}"
    clicks.write_text("\n".join(lines) + "\n", encoding="utf-8")
    assert calibrate(*base, "--clicks", str(clicks)) == 2
    err = capsys.readouterr().err
    assert "misses a marked point by" in err and "a point is mistyped or mismatched" in err
    assert "without line 6" in err and err.count("\n") == 1

    clicks.write_text("612 480 <1; 1>\n", encoding="utf-8")
    assert calibrate(*base, "--clicks", str(clicks)) == 2
    assert f"{clicks}:1: expected 'u v x y'" in capsys.readouterr().err


def test_the_grid_picture_is_written_for_marking_points_by_hand(askew_navlab, tmp_path, capsys):
    picture = tmp_path / "grid.png"
    source = str(askew_navlab[0])
    assert calibrate("--source", source, "--map", "navlab.txt", "--grid", str(picture)) == 0
    assert "--clicks FILE" in capsys.readouterr().out
    drawn, frame = cv2.imread(str(picture)), cv2.imread(source)
    assert drawn.shape == frame.shape and (drawn != frame).any()


def test_the_table_written_is_one_a_launch_file_reads_back(askew_navlab, tmp_path, capsys):
    source = str(askew_navlab[0])
    prefix = tmp_path / "cal"
    assert calibrate("--source", source, "--map", "navlab.txt", "--out", str(prefix)) == 0
    capsys.readouterr()
    pasted = shipped("navlab-camera.toml") + "\n" + prefix.with_suffix(".toml").read_text()
    launch = tmp_path / "navlab-camera.toml"
    launch.write_text(pasted, encoding="utf-8")
    config = load(launch)
    assert config.camera == "rendered" and config.camera_gps.height == 2.5
    assert config.camera_gps.points == [tuple(p) for p in table(prefix)["points"]]

    # --write puts it there itself: the table replaced, its source kept, nothing else changed
    shutil.copy(MAPS / "navlab.txt", tmp_path / "navlab.txt")
    shutil.copy(source, tmp_path / "floor.png")
    text = (LAUNCH / "navlab-camera.toml").read_text().replace("../maps/", "")
    text += '\n[camera_gps]\nsource = "floor.png"  # the lab camera\npoints = []\n'
    launch.write_text(text, encoding="utf-8")
    before = tomllib.loads(launch.read_text())
    clash = ("--launch", str(launch), "--write", "--out", str(launch.with_suffix("")))
    assert calibrate(*clash) == 2  # PREFIX.toml would be the launch file itself: refused
    assert "is one of the inputs" in capsys.readouterr().err
    assert tomllib.loads(launch.read_text()) == before
    written = ("--launch", str(launch), "--height", "2.4", "--write", "--out", str(prefix))
    assert calibrate(*written) == 0  # its source, the launch file's own
    assert f"written into {launch}" in capsys.readouterr().out
    after = tomllib.loads(launch.read_text())
    assert after.pop("camera_gps") == {"source": "floor.png", **table(prefix)}
    before.pop("camera_gps")
    assert after == before
    assert load(launch).camera_gps.height == 2.4


def test_the_optics_renderers_empty_floor_calibrates_too(tmp_path, capsys):
    """sim/optics.py: a true 3-D pinhole (tilted, yawed, rolled, its principal point off
    centre, vignetting, a lab floor around the arena), not base.camera's homography."""
    optics = pytest.importorskip("sim.optics")
    truth = read_map(MAPS / "navlab.txt")
    setup = optics.CONDITIONS["everything"].setup(truth)
    lens = optics.Optics(truth, setup, seed=2)
    source = tmp_path / "floor.npy"
    np.save(source, lens.empty())
    prefix = tmp_path / "cal"
    x0, y0 = lens.nadir
    code = calibrate(
        "--source", str(source), "--map", "navlab.txt", "--height", str(lens.height),
        "--nadir", f"{x0},{y0}", "--out", str(prefix),
    )  # fmt: skip
    assert code == 0, capsys.readouterr().err
    camera = fitted_camera(prefix, truth)
    grid = np.array([(r * CELL, c * CELL, 0.0) for r in range(21) for c in range(28)])
    u, v = camera.project(grid[:, 0], grid[:, 1])
    assert np.hypot(*(np.column_stack([u, v]) - lens.camera.project(grid)).T).max() < 0.5
    assert (obstacle_grid(lens.empty(), camera, truth.shape) == truth).all()


def test_a_still_image_is_a_frame_source_too(tmp_path):
    """camera_gps/frames.py's `image:PATH` (or a bare image path): every frame the same, in
    gray, 8 bits."""
    from camera_gps.frames import open_source

    gray = np.random.default_rng(1).integers(0, 255, (48, 64), dtype=np.uint8)
    colour = cv2.merge([gray, gray, gray])
    cv2.imwrite(str(tmp_path / "floor.png"), colour)
    np.save(tmp_path / "floor.npy", gray.astype(np.float64))  # a float array, as saved
    for spec in (f"image:{tmp_path / 'floor.png'}", str(tmp_path / "floor.png")):
        still = open_source(spec, None, None, None)  # type: ignore[arg-type]
        assert (still.empty() == gray).all() and (still.frame() == gray).all()
    still = open_source(str(tmp_path / "floor.npy"), None, None, None)  # type: ignore[arg-type]
    assert still.empty().dtype == np.uint8 and (still.empty() == gray).all()
    with pytest.raises(SystemExit, match="cannot read the image"):
        open_source(f"image:{tmp_path / 'nowhere.png'}", None, None, None)  # type: ignore[arg-type]


# -- through a lens that bends the floor's lines --------------------------------------------

PATTERN, SQUARE = (9, 6), 0.025


@pytest.fixture(scope="module")
def distorted(tmp_path_factory) -> tuple[Path, Optics, LensFit]:
    """sim/optics.py's "distorted" camera (k1 = −0.15, k2 = 0.05: the frame's corners moved by
    about 60 px), its lens fitted on 12 checkerboard shots spread over the frame (about 0.5 s
    each), written as `seeingeye camera lens --out` writes it, and its empty floor."""
    truth = read_map(MAPS / "navlab.txt")
    optics = Optics(truth, CONDITIONS["distorted"].setup(truth), seed=1)
    poses_ = spread_board_poses(optics.setup.lens, PATTERN, SQUARE, 12, np.random.default_rng(3))
    shots = [optics.checkerboard(PATTERN, SQUARE, pose=pose).image for pose in poses_]
    fit = calibrate_lens(shots, PATTERN, SQUARE)
    folder = tmp_path_factory.mktemp("distorted")
    (folder / "lens.toml").write_text(lens_text(fit, "12 shots", PATTERN, SQUARE), "utf-8")
    np.save(folder / "floor.npy", optics.empty())
    return folder, optics, fit


def test_calibrate_through_the_lens_proposes_points_that_find_every_robot_within_3_mm(
    distorted, tmp_path, capsys
):
    folder, optics, fit = distorted
    assert fit.rms < 0.1 and fit.views == 12
    truth = optics.truth
    prefix = tmp_path / "cal"
    x0, y0 = optics.nadir
    base = (
        "--source", str(folder / "floor.npy"), "--map", "navlab.txt", "--height",
        str(optics.height), "--nadir", f"{x0},{y0}", "--out", str(prefix),
    )  # fmt: skip
    code = calibrate(*base, "--lens", str(folder / "lens.toml"))
    out = capsys.readouterr().out
    assert code == 0, out
    assert "the points proposed on the frame undistorted" in out
    proposed = re.search(r"# (\d+) points proposed: 4 of the floor's 4 corners", out)
    assert proposed and int(proposed.group(1)) >= 60, out
    error = re.search(r"\(in undistorted pixels\): median ([\d.]+) px, worst ([\d.]+) px", out)
    assert error and float(error.group(2)) < 1.0, out
    assert f"the map's, all {truth.size} cells" in out
    t = table(prefix)  # the lens's keys in the table, exactly as given
    given = tomllib.loads((folder / "lens.toml").read_text(encoding="utf-8"))
    assert (t["lens_matrix"], t["distortion"]) == (given["lens_matrix"], given["distortion"])
    assert tomllib.loads(out)["camera_gps"] == t
    camera = fitted_camera(prefix, truth)
    assert camera.lens
    # the points are the raw frame's pixels: the true lens puts their floor points there
    marks = np.array(t["points"])
    true = optics.camera.project(np.column_stack([marks[:, 2:4], np.zeros(len(marks))]))
    assert np.hypot(*(true - marks[:, :2]).T).max() < 0.5
    # the floor's grid vertices, its corners included, where the true camera sees them
    grid = np.array([(r * CELL, c * CELL, 0.0) for r in range(21) for c in range(28)])
    u, v = camera.project(grid[:, 0], grid[:, 1])
    assert np.hypot(*(np.column_stack([u, v]) - optics.camera.project(grid)).T).max() < 0.5
    assert (obstacle_grid(optics.empty(), camera, truth.shape) == truth).all()
    # robots over the whole floor, 30 cm apart and in its edge cells, through the written
    # camera: every one found within 3 mm
    rows, cols = truth.shape
    free = [tuple(int(i) for i in c) for c in np.argwhere(truth == FREE)]
    edge = [c for c in free if c[0] in (0, rows - 1) or c[1] in (0, cols - 1)]
    cells = [c for c in free if c[0] % 3 == 0 and c[1] % 3 == 0]
    cells += [c for c in edge if sum(c) % 4 == 1 and c not in cells]
    rnd = np.random.default_rng(7)
    empty = optics.empty()
    errors = []
    for batch in np.array_split(rnd.permutation(len(cells)), math.ceil(len(cells) / 12)):
        robots = [Seen(*centre(cells[i]), float(rnd.uniform(-math.pi, math.pi))) for i in batch]
        found = poses(optics.frame(robots), empty, camera)
        for robot in robots:
            errors.append(min((math.dist(p[:2], (robot.x, robot.y)) for p in found), default=1))
    assert len(cells) >= 70 and sum(c in edge for c in cells) >= 30
    assert max(errors) < 0.003, sorted(errors)[-5:]  # measured: 0.53 mm RMS, worst 1.3 mm

    # without the lens the same frame proposes nothing: the corners are tens of pixels
    # from where the floor's outline puts them
    assert calibrate(*base) == 2
    err = capsys.readouterr().err
    assert "corners in view matched a corner in the frame" in err and err.count("\n") == 1
    assert "--lens FILE.toml" in err


def test_a_launch_files_lens_is_used_and_kept_by_write(distorted, tmp_path, capsys):
    folder, optics, fit = distorted
    shutil.copy(MAPS / "navlab.txt", tmp_path / "navlab.txt")
    shutil.copy(folder / "floor.npy", tmp_path / "floor.npy")
    text = (LAUNCH / "navlab-camera.toml").read_text().replace("../maps/", "")
    x0, y0 = optics.nadir
    text += (
        f'\n[camera_gps]\nsource = "floor.npy"\nheight = {optics.height}\n'
        f"nadir = [{x0}, {y0}]\nlens_matrix = {list(fit.matrix)}\n"
        f"distortion = {list(fit.distortion)}\npoints = []\n"
    )
    launch = tmp_path / "lab.toml"
    launch.write_text(text, encoding="utf-8")
    before = tomllib.loads(text)
    prefix = tmp_path / "cal"
    assert calibrate("--launch", str(launch), "--write", "--out", str(prefix)) == 0
    out = capsys.readouterr().out
    assert f"the lens of {launch}" in out and "(its source kept, and the lens used)" in out
    after = tomllib.loads(launch.read_text(encoding="utf-8"))
    setup = after.pop("camera_gps")
    assert setup == {"source": "floor.npy", **table(prefix)}
    assert (setup["lens_matrix"], setup["distortion"]) == (list(fit.matrix), list(fit.distortion))
    before.pop("camera_gps")
    assert after == before
    loaded = load(launch).camera_gps
    assert (loaded.lens_matrix, loaded.distortion) == (fit.matrix, fit.distortion)
    assert len(loaded.points) >= 40

    # a --lens file without the keys is one line
    (tmp_path / "empty.toml").write_text("# nothing\n", encoding="utf-8")
    code = calibrate("--launch", str(launch), "--lens", str(tmp_path / "empty.toml"))
    err = capsys.readouterr().err
    assert code == 2 and "no lens_matrix and distortion in it" in err and err.count("\n") == 1
