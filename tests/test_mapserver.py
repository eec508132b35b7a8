"""map_server maps in and out: pairs made by another writer (OpenCV here, a YAML by hand, as
nav2's map_saver or a SLAM run leaves them), and our export read back as map_server reads it."""

from __future__ import annotations

import subprocess
import sys

import cv2
import numpy as np
import pytest
from conftest import MAPS, ROOT, grid

from base.errors import MapError
from base.launchfile import load
from base.mapfile import format_map, read_map
from base.mapserver import import_map_server

# Our expected grid (rows along x, columns along y), 7 × 5 cells of 0.1 m, drawn below at
# 0.05 m a pixel with a few cells that the import must judge.
EXPECTED = """\
#####
#...#
#.#.#
#..##
#####
#####
#####"""
POCKET = (5, 1)  # free in the drawing but walled off from the rest: dropped
STRAY = (2, 2)  # free in the drawing but for one occupied pixel: a wall
MOSTLY_UNKNOWN = (3, 3)  # three of its four pixels unknown: a wall
SPECK = (1, 1)  # one of its four pixels unknown: free
GREY_ROW = 6  # all unknown: walls

FREE, OCCUPIED, UNKNOWN = 254, 0, 205


def drawing(negate: bool = False) -> np.ndarray:
    """The image of EXPECTED at 2 × 2 pixels a cell (height along y, width along x, image
    rows running down while y runs up), with the cells above drawn as they say."""
    cells = grid(EXPECTED).copy()
    for cell in (POCKET, STRAY, MOSTLY_UNKNOWN):
        cells[cell] = 0
    rows, cols = cells.shape
    image = np.full((cols * 2, rows * 2), FREE, np.uint8)

    def block(r: int, c: int) -> tuple[slice, slice]:
        v = (cols - 1 - c) * 2
        return slice(v, v + 2), slice(r * 2, r * 2 + 2)

    for r in range(rows):
        for c in range(cols):
            if cells[r, c] == 1:
                image[block(r, c)] = OCCUPIED
    for c in range(cols):
        image[block(GREY_ROW, c)] = UNKNOWN
    vs, us = block(*STRAY)
    image[vs.start, us.start + 1] = OCCUPIED
    vs, us = block(*SPECK)
    image[vs.start, us.start] = UNKNOWN
    vs, us = block(*MOSTLY_UNKNOWN)
    image[vs, us] = UNKNOWN
    image[vs.start, us.start] = FREE
    return 255 - image if negate else image


def write_pair(folder, name, pixels, **meta) -> str:
    suffix = meta.pop("suffix", ".pgm")
    cv2.imwrite(str(folder / f"{name}{suffix}"), pixels)
    fields = {
        "image": f"{name}{suffix}",
        "resolution": 0.05,
        "origin": "[-3.2, 1.5, 0.0]",
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        "mode": "trinary",
    } | meta
    text = "".join(f"{k}: {v}\n" for k, v in fields.items())
    (folder / f"{name}.yaml").write_text(text)
    return str(folder / f"{name}.yaml")


def test_a_slam_map_becomes_our_grid_with_the_unreachable_pocket_dropped(tmp_path):
    path = write_pair(tmp_path, "office", drawing())
    imported = import_map_server(path, 0.1)
    assert format_map(imported.grid) == EXPECTED.splitlines()
    assert (imported.regions, imported.dropped) == (2, 1)
    assert "dropped 1 other (1 cells) as obstacles" in imported.summary(path)
    # negate: white is occupied; the same floor
    negated = write_pair(tmp_path, "negated", drawing(negate=True), negate=1)
    assert format_map(import_map_server(negated, 0.1).grid) == EXPECTED.splitlines()


def test_thresholds_png_and_coarser_cells(tmp_path):
    image = drawing()
    # thresholds 0.6 and 0.9: a grey of 128 (p = 0.5) is free, one of 64 (p = 0.75) unknown
    image[image == UNKNOWN] = 64
    image[image == FREE] = 128
    png = write_pair(tmp_path, "grey", image, suffix=".png", occupied_thresh=0.9, free_thresh=0.6)
    assert format_map(import_map_server(png, 0.1).grid) == EXPECTED.splitlines()
    unknown = write_pair(tmp_path, "unknown", image)
    with pytest.raises(MapError, match="no free cell"):
        import_map_server(unknown, 0.1)
    # cells of 0.2 m, four pixels by four: every one holds a wall pixel or is mostly unknown
    with pytest.raises(MapError, match="no free cell"):
        import_map_server(write_pair(tmp_path, "coarse", drawing()), 0.2)
    # cells of 0.05 m, a pixel each: the stray pixel is a wall of its own, its three
    # neighbours in the drawing's cell free
    fine = import_map_server(write_pair(tmp_path, "fine", drawing()), 0.05).grid
    assert fine.shape == (14, 10)
    r, c = 2 * STRAY[0] + 1, 2 * STRAY[1] + 1  # x along the block's second pixel, y its top
    assert fine[r, c] == 1 and fine[r - 1, c] == fine[r, c - 1] == fine[r - 1, c - 1] == 0


@pytest.mark.parametrize("name", ["navlab.txt", "office.txt", "open.txt"])
def test_export_then_import_gives_the_same_grid(name, tmp_path):
    ours = read_map(MAPS / name)
    done = subprocess.run(
        [sys.executable, "-m", "seeingeye", "maps", "export", str(MAPS / name),
         "--out", str(tmp_path / "floor")],
        capture_output=True, text=True, cwd=ROOT, timeout=60,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    # as map_server reads it: the image's bottom-left pixel is cell ⟨1, 1⟩, free white
    pixels = cv2.imread(str(tmp_path / "floor.pgm"), cv2.IMREAD_UNCHANGED)
    assert pixels.shape == (ours.shape[1], ours.shape[0])
    assert pixels[-1, 0] == (254 if ours[0, 0] == 0 else 0)
    back = subprocess.run(
        [sys.executable, "-m", "seeingeye", "maps", "import", str(tmp_path / "floor.yaml"),
         "--out", str(tmp_path / "back.txt")],
        capture_output=True, text=True, cwd=ROOT, timeout=60,
    )  # fmt: skip
    assert back.returncode == 0, back.stderr
    assert len(back.stderr.strip().splitlines()) == 1
    assert np.array_equal(read_map(tmp_path / "back.txt"), ours)


def test_a_yaml_map_runs_in_explore_and_in_a_launch_file(tmp_path):
    path = write_pair(tmp_path, "office", drawing(), resolution=0.025)  # 4 × 4 pixels a cell
    done = subprocess.run(
        [sys.executable, "-m", "seeingeye", "explore", "--map", path, "--cell", "0.05",
         "--starts", "2,2", "--algorithm", "CP"],
        capture_output=True, text=True, cwd=ROOT, timeout=60,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "explored after" in done.stdout
    launch = tmp_path / "office.toml"
    robot = '[[robot]]\nid = "obs1"\nrole = "observer"\nstart = [2, 2]\n'
    launch.write_text('map = "office.yaml"\ncell = 0.05\n' + robot)
    config = load(launch)
    assert config.truth().shape == (7, 5)
    assert format_map(config.truth()) == EXPECTED.splitlines()


@pytest.mark.parametrize(
    ("meta", "message"),
    [
        ({"image": "missing.pgm"}, "cannot read the image"),
        ({"mode": "fancy"}, "mode must be one of trinary, scale, raw"),
        ({"resolution": "fine"}, "'resolution' must be a float"),
        ({"occupied_thresh": 0.1, "free_thresh": 0.5}, "thresholds must be"),
        ({"origin": "[1, 2, 3, 4]"}, "origin must be [x, y, yaw]"),
    ],
)
def test_a_bad_map_server_pair_is_one_line(meta, message, tmp_path):
    path = write_pair(tmp_path, "bad", drawing(), **meta)
    done = subprocess.run(
        [sys.executable, "-m", "seeingeye", "maps", "import", path],
        capture_output=True, text=True, cwd=ROOT, timeout=60,
    )  # fmt: skip
    assert done.returncode == 2 and message in done.stderr, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
    (tmp_path / "junk.yaml").write_text("image: [unclosed\n")
    with pytest.raises(MapError, match="not YAML"):
        import_map_server(tmp_path / "junk.yaml")
