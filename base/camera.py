"""The ceiling camera's geometry (SPEC §7), shared by the rendered camera and the detector.

A camera looking straight down from height H above the floor point N (its nadir). The floor
plane maps to the image by a homography G: floor metres (x, y, 1) → pixels (u, v, 1). Either
G is the ideal pinhole's — N at the floor's centre, square pixels, u along the floor's y (the
map's columns), v along x (its rows), the focal length chosen so the floor fits the frame with
a small margin — or it is fitted to marked floor points (`calibrated`), which absorbs the
camera's rotation, tilt and offset. A point at height z lies on the ray from the lens (N, H), so
it is seen where that ray meets the floor, N + (p − N) H / (H − z): the e-puck's LEDs, h above
the floor, appear pushed outward from N, and the paper's correction r′ = r (H − h) / H (`lifted`)
undoes it.

A real lens also distorts: straight floor lines bow, most near the frame's corners. With a
lens model (`lens_matrix` K and `distortion`, OpenCV's coefficients k1 k2 p1 p2 [k3 [k4 k5 k6
[s1 s2 s3 s4]]], measured by `camera_gps.lens` on checkerboard shots) the homography maps the
floor to the ideal pinhole's pixels, which the lens then distorts: `project` distorts after
the homography, `floor_point` undistorts (with K again as the new camera matrix, so the ideal
pixels are pixels of the same scale) before its inverse. The camera is then a pinhole again,
and the perspective rule above holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from base.epuck import LED_RING
from base.errors import InputError

WIDTH, HEIGHT = 1280, 960  # pixels, the AVT Marlin F-131B's frame
CAMERA_HEIGHT = 2.5  # metres above the floor
MAX_CALIBRATION_ERROR = 3.0  # pixels: marked points the homography misses by more are a mistake
DISTORTION_COUNTS = (4, 5, 8, 12)  # OpenCV's models without the sensor tilt (τx, τy)
#: undistorting pixels: iterate until the ideal pixel, distorted again, is this near (pixels);
#: OpenCV's default stops after 5 iterations, which leaves ~0.01 px near a barrel's corners
UNDISTORT_CRITERIA = (3, 50, 1e-6)  # cv2.TERM_CRITERIA_COUNT + EPS, iterations, pixels


@dataclass(frozen=True)
class Camera:
    floor: tuple[float, float]  # metres along x (rows) and y (columns)
    height: float = CAMERA_HEIGHT
    width_px: int = WIDTH
    height_px: int = HEIGHT
    margin: float = 0.04  # the ideal frame sees this share beyond the floor: LEDs at the edge,
    # pushed outward by perspective, stay in view
    homography: tuple[float, ...] | None = None  # G, row-major 3 × 3; None: the ideal pinhole's
    nadir: tuple[float, float] | None = None  # N, floor metres; None: the floor's centre
    lens_matrix: tuple[float, ...] | None = None  # K, row-major 3 × 3; None: no distortion
    distortion: tuple[float, ...] | None = None  # OpenCV's k1 k2 p1 p2 [k3 …] (with K)

    @property
    def f(self) -> float:
        """The ideal pinhole's focal length in pixels: the floor (and its margin) fits."""
        span = 1.0 + self.margin
        return self.height * min(
            self.width_px / (span * self.floor[1]), self.height_px / (span * self.floor[0])
        )

    @property
    def below(self) -> tuple[float, float]:
        """N, the floor point under the lens."""
        return self.nadir or (self.floor[0] / 2, self.floor[1] / 2)

    @cached_property
    def matrix(self) -> np.ndarray:
        """G: floor (x, y, 1) → pixel (u, v, 1)."""
        if self.homography is not None:
            return np.asarray(self.homography, dtype=float).reshape(3, 3)
        s = self.f / self.height
        x0, y0 = self.floor[0] / 2, self.floor[1] / 2
        return np.array(
            [[0.0, s, self.width_px / 2 - s * y0], [s, 0.0, self.height_px / 2 - s * x0], [0, 0, 1]]
        )

    @cached_property
    def inverse(self) -> np.ndarray:
        return np.linalg.inv(self.matrix)

    @cached_property
    def pixels_per_metre(self) -> float:
        """The image's scale on the floor at N (the mean of its two axes)."""
        x, y = self.below
        u, v = _apply(self.matrix, np.array([x, x + 0.01, x]), np.array([y, y, y + 0.01]))
        area = abs((u[1] - u[0]) * (v[2] - v[0]) - (u[2] - u[0]) * (v[1] - v[0]))  # of 1 cm²
        return float(math.sqrt(area)) / 0.01

    @property
    def lens(self) -> bool:
        """Whether the camera has a lens model (pixels are distorted)."""
        return self.lens_matrix is not None and self.distortion is not None

    def project(self, x: np.ndarray, y: np.ndarray, z: float | np.ndarray = 0.0):
        """Floor metres (at height z) → pixel (u, v)."""
        nx, ny = self.below
        k = self.height / (self.height - np.asarray(z))
        u, v = _apply(self.matrix, nx + (np.asarray(x) - nx) * k, ny + (np.asarray(y) - ny) * k)
        return self.distorted(u, v) if self.lens else (u, v)

    def floor_point(self, u: np.ndarray, v: np.ndarray):
        """Pixel (u, v) → the floor point (z = 0) seen there."""
        if self.lens:
            u, v = self.undistorted(u, v)
        return _apply(self.inverse, u, v)

    def distorted(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The ideal pinhole's pixels → where the lens puts them (OpenCV's model: normalised
        by K, distorted, back through K). Without a lens, the same pixels."""
        if not self.lens:
            return np.asarray(u, dtype=float), np.asarray(v, dtype=float)
        assert self.lens_matrix is not None and self.distortion is not None
        return distort(self.lens_matrix, self.distortion, u, v)

    def undistorted(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels as the lens shows them → the ideal pinhole's (K as the new camera matrix:
        cv2.undistortPoints, iterated to 1e-6 px). Without a lens, the same pixels."""
        if not self.lens:
            return np.asarray(u, dtype=float), np.asarray(v, dtype=float)
        assert self.lens_matrix is not None and self.distortion is not None
        return undistort(self.lens_matrix, self.distortion, u, v)

    def lifted(self, x: np.ndarray, y: np.ndarray, h: float):
        """The paper's perspective correction: a point h above the floor, seen at floor point
        (x, y), is really at r′ = r (H − h) / H from the point under the camera."""
        nx, ny = self.below
        k = (self.height - h) / self.height
        return nx + (np.asarray(x) - nx) * k, ny + (np.asarray(y) - ny) * k

    def sized(self, width_px: int, height_px: int) -> Camera:
        """The same camera for a frame of another size (a real camera's own)."""
        if (width_px, height_px) == (self.width_px, self.height_px):
            return self
        # the homography and the lens were fitted to the real frames' own pixels: both are
        # kept as they are (only the ideal pinhole's, fitted to the frame, changes)
        return Camera(
            self.floor,
            self.height,
            width_px,
            height_px,
            self.margin,
            self.homography,
            self.nadir,
            self.lens_matrix,
            self.distortion,
        )


def _apply(matrix: np.ndarray, a: np.ndarray, b: np.ndarray):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    w = matrix[2, 0] * a + matrix[2, 1] * b + matrix[2, 2]
    return (
        (matrix[0, 0] * a + matrix[0, 1] * b + matrix[0, 2]) / w,
        (matrix[1, 0] * a + matrix[1, 1] * b + matrix[1, 2]) / w,
    )


def distort(
    lens_matrix: tuple[float, ...], distortion: tuple[float, ...], u: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Ideal pinhole pixels → distorted pixels, OpenCV's model (as cv2.projectPoints): with
    x, y the pixel normalised by K (fx, fy, cx, cy) and r² = x² + y²,
    x″ = x (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶) + 2 p1 x y
    + p2 (r² + 2 x²) + s1 r² + s2 r⁴, y″ likewise (p1 and p2 swapped, s3 and s4), then K."""
    fx, cx, fy, cy = lens_matrix[0], lens_matrix[2], lens_matrix[4], lens_matrix[5]
    k = list(distortion) + [0.0] * (12 - len(distortion))
    k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4 = k
    x = (np.asarray(u, dtype=float) - cx) / fx
    y = (np.asarray(v, dtype=float) - cy) / fy
    r2 = x * x + y * y
    radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
    xy = x * y
    xd = x * radial + 2 * p1 * xy + p2 * (r2 + 2 * x * x) + r2 * (s1 + r2 * s2)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * xy + r2 * (s3 + r2 * s4)
    return fx * xd + cx, fy * yd + cy


def undistort(
    lens_matrix: tuple[float, ...], distortion: tuple[float, ...], u: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distorted pixels → ideal pinhole pixels (cv2.undistortPoints with P = K), iterated to
    UNDISTORT_CRITERIA; `distort`'s inverse."""
    import cv2

    u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
    shape = np.broadcast_shapes(u.shape, v.shape)
    if not math.prod(shape):
        return np.zeros(shape), np.zeros(shape)
    points = np.stack(np.broadcast_arrays(u, v), axis=-1).reshape(-1, 1, 2)
    matrix = np.asarray(lens_matrix, dtype=np.float64).reshape(3, 3)
    coefficients = np.asarray(distortion, dtype=np.float64)
    ideal = cv2.undistortPoints(
        points, matrix, coefficients, None, None, matrix, UNDISTORT_CRITERIA
    ).reshape(-1, 2)
    return ideal[:, 0].reshape(shape), ideal[:, 1].reshape(shape)


def calibrated(
    floor: tuple[float, float],
    points: list[tuple[float, float, float, float]],
    *,
    height: float = CAMERA_HEIGHT,
    nadir: tuple[float, float] | None = None,
    size: tuple[int, int] = (WIDTH, HEIGHT),
    lens_matrix: tuple[float, ...] | None = None,
    distortion: tuple[float, ...] | None = None,
) -> tuple[Camera, float]:
    """The camera whose homography fits marked floor points (u, v pixels; x, y floor metres),
    and its worst reprojection error in pixels. Raises InputError for fewer than four points,
    points that fix no homography (three in a line) or a fit off by more than 3 pixels.

    With a lens (K and distortion coefficients), the marked pixels are as the lens shows
    them: they are undistorted first, the homography is fitted to the ideal pinhole's pixels,
    and the error is measured there (in undistorted pixels, of the same scale as K's)."""
    import cv2

    if len(points) < 4:
        raise InputError(f"camera_points: a homography needs at least 4 points, got {len(points)}")
    marks = np.asarray(points, dtype=np.float64)
    if lens_matrix is not None and distortion is not None:
        marks = marks.copy()
        marks[:, 0], marks[:, 1] = undistort(lens_matrix, distortion, marks[:, 0], marks[:, 1])
    matrix, _ = cv2.findHomography(marks[:, 2:4], marks[:, 0:2], 0)
    if matrix is None or not np.isfinite(matrix).all() or abs(np.linalg.det(matrix)) < 1e-12:
        raise InputError("camera_points: these points fix no homography (are three in a line?)")
    u, v = _apply(matrix, marks[:, 2], marks[:, 3])
    worst = float(np.max(np.hypot(u - marks[:, 0], v - marks[:, 1])))
    if worst > MAX_CALIBRATION_ERROR:
        raise InputError(
            f"camera_points: the best homography misses a marked point by {worst:.1f} px "
            f"(more than {MAX_CALIBRATION_ERROR:g}): a point is mistyped or mismatched"
        )
    matrix = matrix / matrix[2, 2]
    camera = Camera(
        floor,
        height,
        size[0],
        size[1],
        homography=tuple(matrix.ravel().tolist()),
        nadir=nadir,
        lens_matrix=lens_matrix if distortion is not None else None,
        distortion=distortion if lens_matrix is not None else None,
    )
    return camera, worst


def led_spacing(ring: float = LED_RING) -> tuple[float, float]:
    """The front LEDs' distances: A to B (= A to C, 45° apart) and B to C (90° apart)."""
    return 2 * ring * math.sin(math.pi / 8), ring * math.sqrt(2)
