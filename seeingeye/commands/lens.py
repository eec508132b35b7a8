"""`seeingeye camera lens`: the lens's distortion from checkerboard shots, as the launch file's
`[camera_gps]` keys `lens_matrix` and `distortion`.

The shots are image files (`--images GLOB`, read greyscale) or every N-th frame of a video
(`--video PATH --every N`), of a printed checkerboard held in front of the camera in many
poses: near and far, tilted, and in every part of the frame, its corners above all.
`camera_gps.lens.calibrate_lens` finds the board in each and fits the lens; the command prints
the fit's RMS reprojection error, the views used, the coefficients and how far the lens moves
the frame's corners, as TOML comments, then the two keys to paste into `[camera_gps]` (and
writes the same text to `--out FILE.toml`).
"""

from __future__ import annotations

import argparse
import glob
import math
import re
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from base.camera import undistort
from base.errors import InputError
from camera_gps.lens import MIN_REACH, LensFit, calibrate_lens


def lens(args: argparse.Namespace) -> int:
    if (args.images is None) == (args.video is None):
        raise InputError("camera lens: give the checkerboard shots, --images GLOB or --video PATH")
    pattern = parse_pattern(args.pattern)
    if args.images is not None:
        paths = image_paths(args.images)
        named = args.images[0] if len(args.images) == 1 else f"{paths[0]} … {paths[-1]}"
        origin = f"{len(paths)} images ({named})"
        fit = calibrate_lens(_images(paths), pattern, args.square)
    else:
        origin = f"one frame in {args.every} of {args.video}"
        frames = _frames(args.video, args.every)  # many without the board: turned down fast
        fit = calibrate_lens(frames, pattern, args.square, quick=True)
    text = lens_text(fit, origin, pattern, args.square)
    if args.out:
        out = Path(args.out)
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(text, encoding="utf-8")
        except OSError as err:
            raise InputError(f"{out}: cannot write: {err.strerror or err}") from err
        text += f"# written to {out}\n"
    print(text, end="")
    return 0


def image_paths(patterns: list[str]) -> list[str]:
    """The files the patterns name (globs, quoted or expanded by the shell), sorted."""
    paths: set[str] = set()
    for pattern in patterns:
        found = glob.glob(pattern, recursive=True)
        if not found:
            raise InputError(f"--images {pattern}: no file matches")
        paths.update(found)
    return sorted(paths)


def parse_pattern(text: str) -> tuple[int, int]:
    """'9x6' (or 9×6, 9,6): the board's inner corners, columns × rows."""
    match = re.fullmatch(r"\s*(\d+)\s*[x×X,]\s*(\d+)\s*", text)
    if match is None or min(int(match.group(1)), int(match.group(2))) < 2:
        raise InputError(
            f"--pattern {text!r}: expected the board's inner corners as COLUMNSxROWS, such as "
            "9x6 (a board of 10 × 7 squares)"
        )
    return int(match.group(1)), int(match.group(2))


def _images(paths: list[str]) -> Iterator[np.ndarray]:
    for path in paths:
        image = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
        if image is None:
            raise InputError(f"{path}: not an image OpenCV can read")
        yield image


def _frames(path: str, every: int) -> Iterator[np.ndarray]:
    """Every `every`-th frame of a video, greyscale (read one by one: a long video is not
    held in memory)."""
    if "://" not in path and not Path(path).is_file():
        raise InputError(f"--video {path}: no such video file")
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)  # ours is the one line
    capture = cv2.VideoCapture(path)
    try:
        if not capture.isOpened():
            raise InputError(f"--video {path}: OpenCV cannot open it as a video")
        index, taken = 0, 0
        while capture.grab():
            if index % every == 0:
                ok, frame = capture.retrieve()
                if ok and frame is not None:
                    taken += 1
                    yield frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
            index += 1
        if not taken:
            raise InputError(f"--video {path}: no frame could be read")
    finally:
        capture.release()
        cv2.utils.logging.setLogLevel(level)


def corner_shift(fit: LensFit) -> float:
    """How far the lens moves a pixel of the frame's border, at most (pixels): what the
    distortion is worth where it is strongest."""
    width, height = fit.size
    along = np.linspace(0.0, 1.0, 65)
    ends = np.zeros_like(along), np.ones_like(along)
    u = np.concatenate([along, along, *ends]) * (width - 1)
    v = np.concatenate([*ends, along, along]) * (height - 1)
    ideal_u, ideal_v = undistort(fit.matrix, fit.distortion, u, v)
    return float(np.hypot(ideal_u - u, ideal_v - v).max())


def _number(value: float, digits: int) -> str:
    """A TOML number: `digits` significant digits, never -0.0."""
    rounded = float(f"{value:.{digits}g}") + 0.0
    return repr(rounded) if math.isfinite(rounded) else "nan"


def lens_text(fit: LensFit, origin: str, pattern: tuple[int, int], square: float) -> str:
    """The report as TOML comments, then the two [camera_gps] keys."""
    k = fit.matrix
    names = ("k1", "k2", "p1", "p2", "k3")
    coefficients = ", ".join(
        f"{n} {_number(d, 5)}" for n, d in zip(names, fit.distortion, strict=False)
    )
    report = [
        f"seeingeye camera lens: {origin}, {fit.size[0]} × {fit.size[1]} px; a checkerboard "
        f"of {pattern[0]} × {pattern[1]} inner corners, {square * 1000:g} mm squares",
        f"the board found in {fit.views} of {fit.images} images: RMS reprojection error "
        f"{fit.rms:.3f} px over {fit.views * pattern[0] * pattern[1]} corners",
        f"focal lengths {k[0]:.1f}, {k[4]:.1f} px; principal point {k[2]:.1f}, {k[5]:.1f} px",
        f"distortion {coefficients}",
        f"the lens moves the frame's border by up to {corner_shift(fit):.1f} px",
        f"the corners found reach {100 * fit.reach:.0f} % of the way to the frame's corners "
        "(the least of the four)",
    ]
    if fit.reach < MIN_REACH:
        report.append(
            f"warning: under {100 * MIN_REACH:.0f} %: nearer the frame's corners the "
            "distortion is a guess; shoot the board there too (wholly in view, a little "
            "farther off)"
        )
    report += [
        "paste into the launch file's [camera_gps] table; its points are then pixels as the "
        "lens shows them (mark them on the raw frames)",
    ]
    matrix = ", ".join(_number(n, 8) for n in k)
    distortion = ", ".join(_number(d, 6) for d in fit.distortion)
    lines = [f"# {line}" for line in report]
    lines += [f"lens_matrix = [{matrix}]", f"distortion = [{distortion}]"]
    return "\n".join(lines) + "\n"
