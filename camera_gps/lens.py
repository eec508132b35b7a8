"""The lens's distortion measured on checkerboard shots. Pure: images in, a lens model out.

A printed checkerboard (`pattern` inner corners, columns × rows as OpenCV counts them, squares
`square` metres wide) held in front of the camera in many poses — near and far, tilted, in
every part of the frame, its corners most of all, where distortion is strongest. In each
image OpenCV finds the board (`findChessboardCorners`, then `cornerSubPix` to a few
hundredths of a pixel); `calibrateCamera` fits the pinhole's camera matrix K and OpenCV's distortion
coefficients k1 k2 p1 p2 k3 to all the views at once. The RMS reprojection error says how
well the model fits what was found. `base.camera.Camera` takes K and the coefficients
(`lens_matrix`, `distortion`) and undistorts pixels before its homography.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from base.errors import InputError

MIN_VIEWS = 5  # images that show the board: fewer fix no distortion
MAX_RMS = 1.0  # pixels: a fit whose corners are missed by more is no lens model
#: the shots should reach at least this share of the way from the principal point to each of
#: the frame's corners: beyond, the distortion is extrapolated, and a polynomial's k3 runs off
#: (sim/optics's barrel lens, 15 shots each: reaching 43 %, they fit to 0.03 px RMS, yet their
#: rays are 21 px off at the frame's corners; reaching 77 %, 0.05 px RMS and within 0.3 px)
MIN_REACH = 0.7
#: cornerSubPix's half window, pixels: on sim/optics's boards (squares 10–50 px wide) 7 measured
#: best of 3 to 11, 0.05 px RMS on sharp shots, 0.18 px on blurred noisy ones
SUBPIX_WINDOW = (7, 7)
SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)
FIND_FLAGS = cv2.CALIB_CB_ADAPTIVE_THRESH + cv2.CALIB_CB_NORMALIZE_IMAGE


@dataclass(frozen=True)
class LensFit:
    """A lens model measured on checkerboard shots."""

    matrix: tuple[float, ...]  # K, row-major 3 × 3: fx 0 cx / 0 fy cy / 0 0 1, pixels
    distortion: tuple[float, ...]  # OpenCV's k1 k2 p1 p2 k3
    rms: float  # pixels: the RMS reprojection error of every corner found
    views: int  # images in which the board was found (and used)
    images: int  # images given
    size: tuple[int, int]  # the images' width and height, pixels
    reach: float  # how far the corners found go from the principal point towards the frame's
    # corners, as a share of the way: the least over the four (1: into every corner)


def board_points(pattern: tuple[int, int], square: float) -> np.ndarray:
    """The board's inner corners on the board (metres, z = 0), row by row of the pattern, as
    findChessboardCorners orders them."""
    cols, rows = pattern
    return np.array(
        [(i * square, j * square, 0.0) for j in range(rows) for i in range(cols)], np.float32
    )


def find_board(
    image: np.ndarray, pattern: tuple[int, int], quick: bool = False
) -> np.ndarray | None:
    """The board's inner corners in a greyscale image, sub-pixel (N, 2), or None. `quick`:
    OpenCV's fast check first, which turns down an image without a board in a few hundredths
    of a second (the full search can take seconds) and now and then a blurred board too."""
    flags = FIND_FLAGS + (cv2.CALIB_CB_FAST_CHECK if quick else 0)
    found, corners = cv2.findChessboardCorners(image, pattern, flags=flags)
    if not found:
        return None
    corners = cv2.cornerSubPix(image, corners, SUBPIX_WINDOW, (-1, -1), SUBPIX_CRITERIA)
    return corners.reshape(-1, 2)


def calibrate_lens(
    images: Iterable[np.ndarray],
    pattern: tuple[int, int] = (9, 6),
    square: float = 0.025,
    *,
    quick: bool = False,
) -> LensFit:
    """The lens model of checkerboard shots (greyscale uint8 images of one size; `quick`:
    images without a board turned down fast, as `find_board`, for a video's frames). Raises
    InputError, one line, for images of several sizes, fewer than MIN_VIEWS images showing
    the board, or a fit that misses the corners by more than MAX_RMS px or is no camera's."""
    cols, rows = pattern
    objects, pixels = [], []
    size: tuple[int, int] | None = None
    given = 0
    for image in images:
        given += 1
        image = np.asarray(image)
        if image.ndim != 2 or image.dtype != np.uint8 or image.size == 0:
            raise InputError(f"image {given}: not a greyscale 8-bit image")
        shape = (image.shape[1], image.shape[0])
        if size is None:
            size = shape
        elif shape != size:
            raise InputError(
                f"image {given} is {shape[0]} × {shape[1]} px, the first {size[0]} × {size[1]}: "
                "one camera's images are all of one size"
            )
        corners = find_board(image, pattern, quick)
        if corners is not None:
            objects.append(board_points(pattern, square))
            pixels.append(corners.astype(np.float32))
    if not pixels and given:
        raise InputError(
            f"the checkerboard ({cols} × {rows} inner corners) was found in none of the {given} "
            f"images: is that its pattern (a board of {cols + 1} × {rows + 1} squares), and is "
            "it wholly in view, with a white margin?"
        )
    if len(pixels) < MIN_VIEWS or size is None:
        raise InputError(
            f"the checkerboard ({cols} × {rows} inner corners) was found in {len(pixels)} of "
            f"{given} images (at least {MIN_VIEWS} needed): take more, closer, filling the "
            "frame's corners"
        )
    rms, matrix, distortion, _, _ = cv2.calibrateCamera(objects, pixels, size, None, None)
    matrix, distortion = np.asarray(matrix, float), np.asarray(distortion, float).ravel()
    if not (math.isfinite(rms) and np.isfinite(matrix).all() and np.isfinite(distortion).all()):
        raise InputError("the lens fit failed (no finite solution): take more varied shots")
    if rms > MAX_RMS:
        raise InputError(
            f"the lens fit misses the board's corners by {rms:.2f} px RMS (more than "
            f"{MAX_RMS:g}): is the pattern {cols} × {rows} inner corners, the board flat and "
            "the shots sharp?"
        )
    fx, cx, fy, cy = matrix[0, 0], matrix[0, 2], matrix[1, 1], matrix[1, 2]
    if fx <= 0 or fy <= 0 or not (0 <= cx < size[0] and 0 <= cy < size[1]):
        raise InputError(
            f"the lens fit is no camera's (focal lengths {fx:.0f}, {fy:.0f} px, principal "
            f"point {cx:.0f}, {cy:.0f}): take more varied shots, tilted, filling the frame"
        )
    return LensFit(
        matrix=tuple(float(k) for k in matrix.ravel()),
        distortion=tuple(float(k) for k in distortion[:5]),
        rms=float(rms),
        views=len(pixels),
        images=given,
        size=size,
        reach=reach(np.vstack(pixels), (cx, cy), size),
    )


def reach(corners: np.ndarray, principal: tuple[float, float], size: tuple[int, int]) -> float:
    """How far towards the frame's corners the corners found go: in each quadrant about the
    principal point, the farthest one's distance over that frame corner's; the least of the
    four."""
    centre = np.asarray(principal, dtype=np.float64)
    offsets = np.asarray(corners, dtype=np.float64).reshape(-1, 2) - centre
    shares = []
    for su in (-1.0, 1.0):
        for sv in (-1.0, 1.0):
            corner = np.array([0.0 if su < 0 else size[0] - 1, 0.0 if sv < 0 else size[1] - 1])
            inside = (np.sign(offsets[:, 0]) == su) & (np.sign(offsets[:, 1]) == sv)
            far = float(np.linalg.norm(offsets[inside], axis=1).max()) if inside.any() else 0.0
            shares.append(far / float(np.linalg.norm(corner - centre)))
    return min(shares)
