"""Maps as ROS users have them: a map_server pair, a YAML file and a PGM or PNG image (what
nav2's map_saver writes and map_server loads; the format of `nav2_map_server/src/map_io.cpp`).

    image: office.pgm          # beside the YAML file, or absolute
    resolution: 0.05           # metres per pixel
    origin: [-10.0, -5.0, 0.0] # the lower-left pixel's pose in the SLAM map frame
    negate: 0                  # 1: white is occupied
    occupied_thresh: 0.65
    free_thresh: 0.25
    mode: trinary              # or scale, raw

A pixel's occupancy is p = (255 − v) / 255 (v / 255 with `negate`), v the mean of its colour
channels: occupied above `occupied_thresh`, free below `free_thresh`, unknown between (`raw`:
v itself, 0–100 a percentage, above 100 unknown; `scale`: a transparent pixel is unknown).

Our grid has cells of `cell` metres (row k along x, column j along y, from the image's lower
left corner, whatever its `origin` in the map frame it came from: our floor's frame starts
there): a cell is an obstacle where any occupied pixel falls in it, or where most of it
is unknown; else free. Only the largest free region (4-connected) stays free: the robots could
never reach the others, and `Imported.dropped` says what went. `export_map_server` writes the
pair back, a pixel a cell, the map frame's origin ours.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml
from scipy import ndimage

from base.errors import MapError
from base.grid import FREE, OBSTACLE, UNKNOWN

CELL = 0.10  # metres: the e-puck floor's cell, the default size of an imported cell
MODES = ("trinary", "scale", "raw")
# map_saver's trinary image: free white, occupied black, unknown grey
SAVED = {FREE: 254, OBSTACLE: 0, UNKNOWN: 205}


@dataclass(frozen=True)
class Imported:
    """A map_server map as our grid, and what the import changed."""

    grid: np.ndarray
    cell: float
    regions: int  # free regions found; all but the largest became obstacles
    dropped: int  # free cells in those
    pixels: tuple[int, int]  # the image's width and height

    def summary(self, source: str) -> str:
        rows, cols = self.grid.shape
        free = int(np.count_nonzero(self.grid == FREE))
        kept = f"{rows} × {cols} cells of {self.cell:g} m, {free} free"
        if self.regions <= 1:
            return f"{source}: {kept}"
        others = self.regions - 1
        return (
            f"{source}: {kept}; kept the largest free region, dropped {others} other"
            f"{'s' if others > 1 else ''} ({self.dropped} cells) as obstacles"
        )


def _field(meta: dict, key: str, kind: type, where: str, default: object = None) -> object:
    value = meta.get(key, default)
    if value is None:
        raise MapError(where, None, f"no '{key}'")
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool):
        raise MapError(where, None, f"'{key}' must be a {kind.__name__}, got {value!r}")
    return value


def read_yaml(path: Path) -> dict:
    where = str(path)
    try:
        meta = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise MapError(where, None, f"cannot read: {err.strerror or err}") from err
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise MapError(where, None, f"not YAML: {str(err).splitlines()[0]}") from err
    if not isinstance(meta, dict):
        raise MapError(where, None, "not a map_server YAML file (expected keys: image, ...)")
    return meta


def occupancy(path: Path, meta: dict) -> tuple[np.ndarray, float]:
    """Each pixel's state (row 0 the image's bottom row, i.e. y grows with the row), and the
    resolution."""
    where = str(path)
    image = Path(str(_field(meta, "image", str, where)))
    image = image if image.is_absolute() else path.parent / image
    resolution = float(_field(meta, "resolution", float, where))  # type: ignore[arg-type]
    if not (math.isfinite(resolution) and 1e-4 <= resolution <= 100):
        raise MapError(where, None, f"resolution must be 0.0001 to 100 m, got {resolution!r}")
    negate = _field(meta, "negate", int, where, 0)
    occupied = float(_field(meta, "occupied_thresh", float, where, 0.65))  # type: ignore[arg-type]
    free = float(_field(meta, "free_thresh", float, where, 0.25))  # type: ignore[arg-type]
    if not 0 <= free <= occupied <= 1:
        raise MapError(where, None, "thresholds must be 0 ≤ free_thresh ≤ occupied_thresh ≤ 1")
    origin = meta.get("origin", [0.0, 0.0, 0.0])
    if not (
        isinstance(origin, list)
        and len(origin) in (2, 3)
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in origin)
    ):
        raise MapError(where, None, f"origin must be [x, y, yaw], got {origin!r}")
    mode = _field(meta, "mode", str, where, "trinary")
    if mode not in MODES:
        raise MapError(where, None, f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    try:
        data = np.frombuffer(image.read_bytes(), np.uint8)
    except OSError as err:
        raise MapError(
            where, None, f"cannot read the image {image}: {err.strerror or err}"
        ) from err
    pixels = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if pixels is None:
        raise MapError(where, None, f"cannot read the image {image}: not a PGM or PNG")
    if pixels.dtype != np.uint8:
        pixels = (pixels // 257).astype(np.uint8) if pixels.dtype == np.uint16 else None
        if pixels is None:
            raise MapError(where, None, f"{image}: 8- or 16-bit images only")
    alpha = None
    if pixels.ndim == 3:
        if pixels.shape[2] == 4:
            alpha = pixels[:, :, 3]
        value = pixels[:, :, :3].mean(axis=2)
    else:
        value = pixels.astype(np.float64)
    state = np.full(value.shape, UNKNOWN, np.int8)
    if mode == "raw":
        state[value <= 100] = FREE
        state[(value <= 100) & (value > occupied * 100)] = OBSTACLE
        state[(value <= 100) & (value >= free * 100) & (value <= occupied * 100)] = UNKNOWN
    else:
        p = value / 255.0 if negate else (255.0 - value) / 255.0
        state[p > occupied] = OBSTACLE
        state[p < free] = FREE
        if mode == "scale" and alpha is not None:
            state[alpha < 255] = UNKNOWN
    return np.flipud(state), resolution


def to_cells(state: np.ndarray, resolution: float, cell: float) -> np.ndarray:
    """Pixels (rows along y, columns along x) into our cells (rows along x, columns along y):
    an obstacle where any occupied pixel falls, or where most of the cell is unknown."""
    height, width = state.shape
    rows = max(1, math.ceil(width * resolution / cell - 1e-9))
    cols = max(1, math.ceil(height * resolution / cell - 1e-9))
    if cell >= resolution:  # each pixel, by its centre, into one cell
        r = np.minimum(((np.arange(width) + 0.5) * resolution / cell).astype(int), rows - 1)
        c = np.minimum(((np.arange(height) + 0.5) * resolution / cell).astype(int), cols - 1)
        index = (r[None, :] * cols + c[:, None]).ravel()
        flat = state.ravel()
        count = np.bincount(index, minlength=rows * cols)
        hit = np.bincount(index, weights=flat == OBSTACLE, minlength=rows * cols)
        unknown = np.bincount(index, weights=flat == UNKNOWN, minlength=rows * cols)
        blocked = (hit > 0) | (unknown * 2 > count) | (count == 0)
    else:  # cells finer than pixels: each cell takes the pixel under its centre
        u = np.minimum(((np.arange(rows) + 0.5) * cell / resolution).astype(int), width - 1)
        v = np.minimum(((np.arange(cols) + 0.5) * cell / resolution).astype(int), height - 1)
        sampled = state[v[None, :], u[:, None]]
        blocked = (sampled != FREE).ravel()
    return np.where(blocked.reshape(rows, cols), OBSTACLE, FREE).astype(np.int8)


def largest_region(grid: np.ndarray) -> tuple[np.ndarray, int, int]:
    """The grid with every free cell outside the largest 4-connected free region an obstacle;
    how many regions there were and how many cells went."""
    labels, count = ndimage.label(grid == FREE)
    if count <= 1:
        return grid, count, 0
    sizes = np.bincount(labels.ravel())[1:]
    keep = 1 + int(np.argmax(sizes))
    dropped = (labels > 0) & (labels != keep)
    out = grid.copy()
    out[dropped] = OBSTACLE
    return out, count, int(np.count_nonzero(dropped))


def import_map_server(path: str | Path, cell: float = CELL) -> Imported:
    """A map_server pair as our grid of `cell`-metre cells; MapError naming the file for
    anything we cannot read."""
    path = Path(path)
    if not (math.isfinite(cell) and 0.01 <= cell <= 10):
        raise MapError(str(path), None, f"a cell must be 0.01 to 10 m, got {cell!r}")
    state, resolution = occupancy(path, read_yaml(path))
    grid, regions, dropped = largest_region(to_cells(state, resolution, cell))
    if regions == 0:
        raise MapError(
            str(path), None, "no free cell: every cell holds an occupied or unknown pixel"
        )
    height, width = state.shape
    return Imported(grid, cell, regions, dropped, (width, height))


def export_map_server(grid: np.ndarray, prefix: str | Path, cell: float = CELL) -> list[Path]:
    """`PREFIX.pgm` and `PREFIX.yaml`: a pixel a cell (trinary, map_saver's grey levels),
    the image's lower left corner at the map frame's origin."""
    prefix = Path(prefix)
    image = prefix.with_suffix(".pgm")
    meta = prefix.with_suffix(".yaml")
    pixels = np.zeros(grid.shape, np.uint8)
    for state, value in SAVED.items():
        pixels[grid == state] = value
    if not cv2.imwrite(str(image), np.flipud(pixels.T).copy()):
        raise OSError(f"cannot write {image}")
    meta.write_text(
        f"image: {image.name}\n"
        "mode: trinary\n"
        f"resolution: {cell:g}\n"
        "origin: [0.0, 0.0, 0.0]\n"
        "negate: 0\n"
        "occupied_thresh: 0.65\n"
        "free_thresh: 0.196\n",
        encoding="utf-8",
    )
    return [meta, image]


def load_map(path: str | Path, cell: float | None = None) -> np.ndarray:
    """Any map a user names: a map_server `.yaml` (into cells of `cell` metres, 0.1 by
    default) or one of ours; MapError naming the file for what cannot be read."""
    path = Path(path)
    if path.suffix.lower() in (".yaml", ".yml"):
        return import_map_server(path, cell or CELL).grid
    from base.mapfile import read_map

    return read_map(path)
