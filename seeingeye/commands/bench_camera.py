"""`seeingeye bench camera`: the camera GPS on rendered frames, against the truth and the paper.

Seven robots at random free cells and headings on navlab, three reflections, uneven lighting;
per frame the detection time and, per robot, the error of the pose found. The paper's centre
rule (D on A→M with AM = MD) runs on the same LEDs beside ours, and the paper's ±2 mm is the
figure to meet.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from base.camera import Camera
from base.epuck import CELL, centre
from base.files import write_json
from base.mapfile import read_map
from camera_gps.detect import find_leds, pose_of, to_floor, triplets
from seeingeye.paths import MAPS
from sim.camera import Renderer, Seen


def _paper_centre(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[float, float]:
    m = (b + c) / 2
    d = m + (m - a)  # AM = MD
    return float(d[0]), float(d[1])


def _p(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def bench_camera(args: argparse.Namespace) -> int:
    truth = read_map(MAPS / "navlab.txt")
    camera = Camera((truth.shape[0] * CELL, truth.shape[1] * CELL))
    rnd = np.random.default_rng(args.seed if hasattr(args, "seed") else 0)
    free = np.argwhere(truth == 0)
    renderer = Renderer(
        camera, truth, lighting=0.3, reflections=[(0.62, 0.81), (1.33, 2.2), (0.9, 1.4)], seed=1
    )
    empty = Renderer(camera, truth, lighting=0.3, seed=2).empty()
    ours, paper, heading, detect, render = [], [], [], [], []
    missed = false = 0
    frames = 40 if args.quick else 200
    for _ in range(frames):
        cells = free[rnd.choice(len(free), 7, replace=False)]
        robots = [Seen(*centre(tuple(c)), float(rnd.uniform(-math.pi, math.pi))) for c in cells]
        t0 = time.perf_counter()
        frame = renderer.frame(robots)
        t1 = time.perf_counter()
        points = to_floor(find_leds(frame, empty), camera)
        found = triplets(points)
        t2 = time.perf_counter()
        render.append(t1 - t0)
        detect.append(t2 - t1)
        missed += max(0, len(robots) - len(found))
        false += max(0, len(found) - len(robots))
        for a, b, c in found:
            x, y, theta = pose_of(points[a], points[b], points[c])
            robot = min(robots, key=lambda r: math.dist((r.x, r.y), (x, y)))
            ours.append(math.dist((x, y), (robot.x, robot.y)))
            paper.append(
                math.dist(_paper_centre(points[a], points[b], points[c]), (robot.x, robot.y))
            )
            heading.append(abs(math.remainder(theta - robot.theta, math.tau)))
    print(f"navlab, 7 robots, 3 reflections, uneven lighting, {frames} rendered 1280 × 960 frames")
    print(f"{'':34}{'median':>10}{'p99':>10}{'worst':>10}")
    rows = [
        ("centre error, ours (mm)", [1e3 * e for e in ours]),
        ("centre error, paper's AM = MD (mm)", [1e3 * e for e in paper]),
        ("heading error (degrees)", [math.degrees(e) for e in heading]),
        ("detection per frame (ms)", [1e3 * t for t in detect]),
        ("rendering per frame (ms)", [1e3 * t for t in render]),
    ]
    for name, values in rows:
        print(
            f"{name:34}{statistics.median(values):10.2f}{_p(values, 0.99):10.2f}{max(values):10.2f}"
        )
    print(
        f"robots missed {missed}, false robots {false}, of {frames * 7} (the paper: ±2 mm a axis)"
    )
    if args.json:
        write_json(
            args.json,
            {
                "ours_m": ours,
                "paper_m": paper,
                "heading_rad": heading,
                "detect_s": detect,
                "render_s": render,
                "missed": missed,
                "false": false,
            },
        )
    return 0
