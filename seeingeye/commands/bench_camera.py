"""`seeingeye bench camera`: the camera GPS on frames it did not draw, per condition.

Frames come from `sim/optics.py`, a renderer with its own 3-D lens model (not the detector's
homography): one row per condition a real camera varies (LED brightness from barely above the
floor to saturated, blur, tilt and yaw, the principal point, vignetting, noise, motion smear,
reflections, and all of them at once), and a row for the simulation's own renderer
(`sim/camera.py`), which the closed-loop missions use. The detector's camera is fitted the way
a user fits it: `calibrated` on eight floor points clicked to ±0.3 px. Through a lens that
bends the floor's lines (the rows "distorted" and "everything-distorted", a barrel lens
moving the frame's corners by about 60 px) the lens is measured first, as a user measures it:
`calibrate_lens` on SHOTS checkerboard shots spread over the frame (QUICK_SHOTS with
`--quick`), rendered anew each run; the eight clicked points are then fitted through it, and
its RMS is printed under the table. Seven robots a frame at random free cells and headings,
the floor's edge cells included. Per row: the centre error (RMS, worst), the heading error
(RMS), robots missed and false robots, the weakest LED's margin and the detection time per
1280 × 960 frame; the issue's targets beside them.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from dataclasses import dataclass, field

import numpy as np

from base.camera import Camera, calibrated
from base.files import write_json
from base.floor import CELL, centre
from base.mapfile import read_map
from camera_gps.detect import sightings, spots
from camera_gps.lens import LensFit, calibrate_lens
from seeingeye.paths import MAPS
from sim.camera import Renderer, Seen
from sim.optics import CONDITIONS, Optics, spread_board_poses

ROBOTS = 7
NEAR = 0.02  # metres: a pose this near a robot is that robot's
ROWS = (
    "nominal",
    "dim",
    "saturated",
    "blurred",
    "askew",
    "principal",
    "vignetting",
    "noisy",
    "smear",
    "reflections",
    "everything",
)
LENS_ROWS = ("distorted", "everything-distorted")  # the lens fitted on checkerboard shots first
SHOTS, QUICK_SHOTS = 12, 8  # checkerboard shots a lens is fitted on
PATTERN, SQUARE = (9, 6), 0.025  # the board: inner corners, a square's side (m)
TARGETS = "targets: centre RMS ≤ 2 mm, worst ≤ 6 mm; heading RMS ≤ 2°; 0 missed, 0 false; ≤ 5 ms"


@dataclass
class Row:
    """One condition's figures."""

    name: str
    errors: list[float] = field(default_factory=list)  # metres
    headings: list[float] = field(default_factory=list)  # radians
    margins: list[float] = field(default_factory=list)
    times: list[float] = field(default_factory=list)  # seconds per frame
    robots: int = 0
    missed: int = 0
    false: int = 0

    def as_json(self) -> dict[str, object]:
        return {
            "condition": self.name,
            "robots": self.robots,
            "missed": self.missed,
            "false": self.false,
            "centre_rms_mm": _rms(self.errors) * 1e3,
            "centre_max_mm": max(self.errors, default=math.nan) * 1e3,
            "heading_rms_deg": math.degrees(_rms(self.headings)),
            "margin_median": statistics.median(self.margins) if self.margins else math.nan,
            "margin_least": min(self.margins, default=math.nan),
            "detect_median_ms": statistics.median(self.times) * 1e3,
            "detect_p99_ms": _p(self.times, 0.99) * 1e3,
        }


def _rms(values: list[float]) -> float:
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else math.nan


def _p(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def measure(
    name: str,
    render,
    empty: np.ndarray,
    camera: Camera,
    truth: np.ndarray,
    frames: int,
    rnd: np.random.Generator,
) -> Row:
    """`frames` frames of ROBOTS robots through `render`, detected through `camera`."""
    row = Row(name)
    free = np.argwhere(truth == 0)
    spots(empty, empty)  # the empty frame's own blobs, once, as the camera process does
    for _ in range(frames):
        cells = free[rnd.choice(len(free), ROBOTS, replace=False)]
        robots = [Seen(*centre(tuple(c)), float(rnd.uniform(-math.pi, math.pi))) for c in cells]
        frame = render(robots)
        started = time.perf_counter()
        found = sightings(frame, empty, camera)
        row.times.append(time.perf_counter() - started)
        seen = [pose for pose, _ in found]
        weakest = [margin for _, margin in found]
        row.robots += len(robots)
        taken: set[int] = set()
        for robot in robots:
            near = [i for i, p in enumerate(seen) if math.dist(p[:2], (robot.x, robot.y)) < NEAR]
            if not near:
                row.missed += 1
                continue
            i = min(near, key=lambda i: math.dist(seen[i][:2], (robot.x, robot.y)))
            taken.add(i)
            x, y, theta = seen[i]
            row.errors.append(math.dist((x, y), (robot.x, robot.y)))
            row.headings.append(abs(math.remainder(theta - robot.theta, math.tau)))
            row.margins.append(weakest[i])
        row.false += len(seen) - len(taken)
    return row


def bench_camera(args: argparse.Namespace) -> int:
    truth = read_map(MAPS / "navlab.txt")
    floor = (truth.shape[0] * CELL, truth.shape[1] * CELL)
    frames = 6 if args.quick else 30
    shots = QUICK_SHOTS if args.quick else SHOTS
    seed = args.seed if getattr(args, "seed", None) is not None else 0
    rnd = np.random.default_rng(seed)
    lens_rnd = np.random.default_rng([seed, 1])  # the lens rows' own: the others stay as they were
    print(
        f"navlab, {ROBOTS} robots a frame at random free cells, {frames} frames a row, "
        "1280 × 960; the camera fitted to 8 floor points clicked to ±0.3 px"
    )
    rows = []
    for name in ROWS:
        setup = CONDITIONS[name].setup(truth)
        optics = Optics(truth, setup, seed=1)
        empty = Optics(truth, setup, seed=2).empty()
        camera, _ = calibrated(
            floor, optics.clicked(8, 0.3, rnd), height=optics.height, nadir=optics.nadir
        )
        rows.append(measure(name, optics.frame, empty, camera, truth, frames, rnd))
        _print(rows[-1], header=len(rows) == 1)
    fits: dict[str, LensFit] = {}
    for name in LENS_ROWS:
        setup = CONDITIONS[name].setup(truth)
        optics = Optics(truth, setup, seed=1)
        poses = spread_board_poses(setup.lens, PATTERN, SQUARE, shots, lens_rnd)
        boards = [optics.checkerboard(PATTERN, SQUARE, pose=pose).image for pose in poses]
        fit = fits[name] = calibrate_lens(boards, PATTERN, SQUARE)
        empty = Optics(truth, setup, seed=2).empty()
        camera, _ = calibrated(
            floor,
            optics.clicked(8, 0.3, lens_rnd),
            height=optics.height,
            nadir=optics.nadir,
            lens_matrix=fit.matrix,
            distortion=fit.distortion,
        )
        rows.append(measure(name, optics.frame, empty, camera, truth, frames, lens_rnd))
        _print(rows[-1], header=False)
    ours = Camera(floor)
    renderer = Renderer(
        ours, truth, lighting=0.3, reflections=[(0.62, 0.81), (1.33, 2.2), (0.9, 1.4)], seed=1
    )
    empty = Renderer(ours, truth, lighting=0.3, seed=2).empty()
    rows.append(measure("sim.camera (ours)", renderer.frame, empty, ours, truth, frames, rnd))
    _print(rows[-1], header=False)
    print(
        f"the lens of the distorted rows, fitted on {shots} checkerboard shots spread over the "
        "frame: "
        + "; ".join(
            f"{name} {fit.rms:.3f} px RMS (k1 {fit.distortion[0]:.4f}, k2 {fit.distortion[1]:.4f})"
            for name, fit in fits.items()
        )
    )
    every = [t for row in rows for t in row.times]
    print(
        f"detection per frame, all rows: median {statistics.median(every) * 1e3:.1f} ms, "
        f"p99 {_p(every, 0.99) * 1e3:.1f} ms"
    )
    print(TARGETS)
    if args.json:
        lenses = {
            name: {
                "shots": fit.images,
                "views": fit.views,
                "rms_px": fit.rms,
                "lens_matrix": list(fit.matrix),
                "distortion": list(fit.distortion),
            }
            for name, fit in fits.items()
        }
        rows_json = [row.as_json() for row in rows]
        write_json(args.json, {"frames": frames, "rows": rows_json, "lenses": lenses})
    return 0


def _print(row: Row, header: bool) -> None:
    if header:
        print(
            f"{'condition':20}{'RMS mm':>8}{'max mm':>8}{'head °':>8}{'missed':>8}{'false':>7}"
            f"{'margin':>8}{'least':>7}{'ms':>7}"
        )
    figures = row.as_json()
    print(
        f"{row.name:20}{figures['centre_rms_mm']:8.2f}{figures['centre_max_mm']:8.2f}"
        f"{figures['heading_rms_deg']:8.2f}{row.missed:>4}/{row.robots:<3}{row.false:>7}"
        f"{figures['margin_median']:8.1f}{figures['margin_least']:7.1f}"
        f"{figures['detect_median_ms']:7.1f}",
        flush=True,
    )
