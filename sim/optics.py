"""A ceiling camera rendered through a physical lens model, independent of the project's own.

What it models: a true 3-D pinhole camera — intrinsics (focal lengths fx, fy in pixels, a
principal point anywhere, OpenCV's distortion k1, k2, p1, p2, k3) and extrinsics (the lens at
floor point (x0, y0), H metres up, looking down, then tilted, yawed about the vertical and
rolled about its own axis) — over the lab's floor. Every pixel centre is cast as a ray onto the
floor (light floor, black strips on the map's obstacle cells, the lab's floor beyond the arena),
4 × 4 sub-pixels where an edge crosses; each robot's body is a dark cylinder (radius RADIUS, up
to 5 cm: its top and, seen obliquely, its side), found by casting each pixel's ray past its
axis; each lit front LED is a 2 mm disc of light lying 4 cm above the floor, sampled forward
(48 equal-area points, each projected and weighted by the projection's local Jacobian, so the
image's area and centroid are exact) and over the exposure (a motion smear along the robot's
heading). Then optics and sensor: a Gaussian PSF over everything (for the lights, the Gaussian
convolved with each pixel's square, so an LED smaller than a pixel keeps its sub-pixel
position), a wider glow carrying a share of the lights' light, vignetting (cos⁴ of the
off-axis angle, raised to a strength), a lighting ramp across the floor, specular reflections
at random floor points, Gaussian and shot noise, saturation at 255, uint8. `checkerboard` shoots
a printed calibration board through the same lens (`spread_board_poses`: poses over the whole
frame, its corners included, as a lens fit needs); `clicked` is what a person marking floor
points on a frame gets.

Why it is independent: the detector (camera_gps/detect.py) maps pixels to the floor by
base.camera's homography and corrects the LEDs' height by its `lifted` rule, and sim/camera.py
renders frames through that very model, so frames from there cannot show an error in it. Here
nothing of base.camera.Camera, its homography, `project`, `floor_point` or `lifted`, nor any
code of sim/camera.py, is used: only facts are shared — the frame's size, the LEDs' height and
ring radius, the cell size, the body's radius, where the front LEDs sit (base.epuck.front_leds),
and the robot record `Seen`, so that both renderers take the same robots. Pure numpy and OpenCV
(Gaussian blurs, the noise generator), no I/O.

Coordinates: floor metres, x along the map's rows, y along its columns, z up; pixels (u, v)
with OpenCV's convention, the centre of pixel (row i, column j) at (u, v) = (j, i).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cached_property

import cv2
import numpy as np

from base.camera import HEIGHT, WIDTH
from base.epuck import LED_HEIGHT, LED_RING, RADIUS, front_leds
from base.floor import CELL
from base.grid import FREE
from sim.camera import Seen

LENS_HEIGHT = 2.5  # metres, the default H
BODY_TOP = 0.05  # metres: the robot's top
LED_RADIUS = 0.001  # metres: a 2 mm disc of light
EDGE_SUBPIXELS = 4  # sub-pixels a side where an edge crosses a pixel
MARGIN_PX = 20.0  # the default lens leaves this much of the frame beyond the floor (and bodies)
NEWTON_STEPS = 30  # undistortion: at most this many Newton steps (it converges in about 5)

Shade = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Lens:
    """Intrinsics in OpenCV's model: a normalised image point (x, y) = (X/Z, Y/Z) in camera
    coordinates (X along u, Y along v, Z along the optical axis) is distorted by
    r² = x² + y², x·(1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x y + p2 (r² + 2x²) (and likewise y),
    then u = fx x_d + cx, v = fy y_d + cy."""

    fx: float
    fy: float
    cx: float
    cy: float
    k1: float = 0.0
    k2: float = 0.0
    p1: float = 0.0
    p2: float = 0.0
    k3: float = 0.0
    width: int = WIDTH
    height: int = HEIGHT

    @property
    def matrix(self) -> np.ndarray:
        """K, OpenCV's camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def distortion(self) -> np.ndarray:
        """OpenCV's distortion vector (k1, k2, p1, p2, k3)."""
        return np.array([self.k1, self.k2, self.p1, self.p2, self.k3])

    @property
    def distorted(self) -> bool:
        return any((self.k1, self.k2, self.p1, self.p2, self.k3))

    def pixels(self, points: np.ndarray) -> np.ndarray:
        """Camera-frame points (N, 3) → pixels (N, 2)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        xd, yd = self.distort(p[:, 0] / p[:, 2], p[:, 1] / p[:, 2])
        return np.column_stack([self.fx * xd + self.cx, self.fy * yd + self.cy])

    def distort(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normalised image coordinates → distorted ones."""
        if not self.distorted:
            return x, y
        r2 = x * x + y * y
        radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3))
        xy = x * y
        return (
            x * radial + 2.0 * self.p1 * xy + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * xy,
        )

    def normalized(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels → undistorted normalised coordinates (x, y): the ray (x, y, 1) in camera
        coordinates. Newton's method on the distortion, to float precision."""
        xd = (np.asarray(u, dtype=np.float64) - self.cx) / self.fx
        yd = (np.asarray(v, dtype=np.float64) - self.cy) / self.fy
        if not self.distorted or xd.size == 0:
            return xd, yd
        x, y = xd.copy(), yd.copy()
        for _ in range(NEWTON_STEPS):
            dx, dy = self._newton_step(x, y, xd, yd)
            x -= dx
            y -= dy
            if max(float(np.abs(dx).max()), float(np.abs(dy).max())) < 1e-15:
                break
        return x, y

    def _newton_step(
        self, x: np.ndarray, y: np.ndarray, xd: np.ndarray, yd: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        k1, k2, k3, p1, p2 = self.k1, self.k2, self.k3, self.p1, self.p2
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        slope = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)  # d radial / d r²
        fx, fy = self.distort(x, y)
        ex, ey = fx - xd, fy - yd
        j11 = radial + 2.0 * x * x * slope + 2.0 * p1 * y + 6.0 * p2 * x
        j22 = radial + 2.0 * y * y * slope + 6.0 * p1 * y + 2.0 * p2 * x
        j12 = 2.0 * x * y * slope + 2.0 * p1 * x + 2.0 * p2 * y
        det = j11 * j22 - j12 * j12  # the Jacobian is symmetric
        return (j22 * ex - j12 * ey) / det, (j11 * ey - j12 * ex) / det


@dataclass(frozen=True)
class Mount:
    """Extrinsics: the lens centre at floor point (x0, y0), `height` metres up. It first looks
    straight down with u along the floor's y and v along its x; then it is tilted by `tilt`
    degrees about its own u axis (the view swings along v), rolled by `roll` about its own
    optical axis, and the whole turned by `yaw` about the vertical. Camera → world is
    Rz(yaw) · M0 · Rx(tilt) · Rz(roll), M0 the straight-down orientation."""

    x0: float
    y0: float
    height: float = LENS_HEIGHT
    tilt: float = 0.0
    yaw: float = 0.0
    roll: float = 0.0

    @cached_property
    def rotation(self) -> np.ndarray:
        """R, world → camera coordinates: X_c = R (P − C)."""
        down = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # symmetric
        turn = _rz(self.yaw) @ down @ _rx(self.tilt) @ _rz(self.roll)
        return turn.T

    @property
    def centre(self) -> np.ndarray:
        return np.array([self.x0, self.y0, self.height])


def _rx(degrees: float) -> np.ndarray:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rz(degrees: float) -> np.ndarray:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Pinhole:
    """A lens on its mount: floor metres ↔ pixels."""

    lens: Lens
    mount: Mount

    @property
    def rvec(self) -> np.ndarray:
        """OpenCV's rotation vector of world → camera."""
        return cv2.Rodrigues(self.mount.rotation)[0].ravel()

    @property
    def tvec(self) -> np.ndarray:
        """OpenCV's translation of world → camera: −R C."""
        return -self.mount.rotation @ self.mount.centre

    def project(self, points: np.ndarray) -> np.ndarray:
        """Floor metres (N, 3) → pixels (N, 2): rotation, perspective divide, distortion."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return self.lens.pixels((p - self.mount.centre) @ self.mount.rotation.T)

    def ray(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Unit world directions (N, 3) of the rays seen at pixels (u, v)."""
        dx, dy, dz = self.directions(*self.lens.normalized(np.ravel(u), np.ravel(v)))
        d = np.column_stack([dx, dy, dz])
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    def floor_at(self, u: np.ndarray, v: np.ndarray, z: float = 0.0) -> np.ndarray:
        """The points (N, 3) at height z seen at pixels (u, v)."""
        x, y = self.hit(*self.lens.normalized(np.ravel(u), np.ravel(v)), z)
        return np.column_stack([x, y, np.full_like(x, z)])

    def directions(
        self, xn: np.ndarray, yn: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World directions (not unit) of camera rays (xn, yn, 1), any array shape."""
        r = self.mount.rotation  # world = Rᵀ camera
        return (
            r[0, 0] * xn + r[1, 0] * yn + r[2, 0],
            r[0, 1] * xn + r[1, 1] * yn + r[2, 1],
            r[0, 2] * xn + r[1, 2] * yn + r[2, 2],
        )

    def hit(
        self, xn: np.ndarray, yn: np.ndarray, z: float | np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Where camera rays (xn, yn, 1) meet the plane at height z (NaN for rays that miss)."""
        dx, dy, dz = self.directions(xn, yn)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(dz < 0, (z - self.mount.height) / dz, np.nan)
        return self.mount.x0 + t * dx, self.mount.y0 + t * dy


@dataclass(frozen=True)
class Imaging:
    """What the light does, in grey levels of the 8-bit frame before saturation."""

    floor: float = 200.0  # the arena's light floor
    strip: float = 30.0  # the black obstacle strips
    body: float = 50.0  # a robot's body
    surround: float = 150.0  # the lab's floor beyond the arena
    led: float = 3000.0  # an LED's radiance: a fully covered, unblurred pixel's grey level
    # (a Condition sets it from the peak it wants: `radiance_for`)
    psf: float = 1.0  # σ of the lens's Gaussian blur, pixels (0: none)
    glow: float = 0.03  # the share of a light source's light spread by the glow
    glow_sigma: float = 5.0  # σ of the glow, pixels
    smear: float = 0.0  # metres an LED moves along its robot's heading during the exposure
    vignetting: float = 0.2  # the falloff is cos(off-axis angle) ** (4 × this)
    ramp: float = 0.0  # the lighting falls by this share across the floor
    ramp_angle: float = 30.0  # the ramp's direction, degrees from the floor's x axis
    noise: float = 2.0  # σ of the sensor's Gaussian noise, grey levels
    shot: float = 0.0  # shot noise: variance grows by this many grey levels² per grey level
    reflections: int = 0  # specular spots a frame, at random floor points
    reflection: float | None = None  # their radiance (None: the LEDs')
    reflection_radius: float = 0.0015  # metres


@dataclass(frozen=True)
class Setup:
    """One camera: its lens, its mount and its light."""

    lens: Lens
    mount: Mount
    imaging: Imaging = field(default_factory=Imaging)

    @property
    def camera(self) -> Pinhole:
        return Pinhole(self.lens, self.mount)


def floor_size(truth: np.ndarray) -> tuple[float, float]:
    """The arena's extent in metres along x (rows) and y (columns)."""
    return truth.shape[0] * CELL, truth.shape[1] * CELL


def fitted(
    floor: tuple[float, float],
    mount: Mount,
    *,
    principal: tuple[float, float] = (0.0, 0.0),
    distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0),
    size: tuple[int, int] = (WIDTH, HEIGHT),
    margin: float = MARGIN_PX,
) -> Lens:
    """The lens (square pixels, principal point `principal` px off the frame's centre) with
    the longest focal length that keeps the floor and anything up to a body's top over it at
    least `margin` px inside the frame, distortion aside (barrel distortion only pulls in)."""
    cx = (size[0] - 1) / 2 + principal[0]
    cy = (size[1] - 1) / 2 + principal[1]
    corners = [(x, y, z) for x in (0.0, floor[0]) for y in (0.0, floor[1]) for z in (0, BODY_TOP)]
    p = (np.array(corners) - mount.centre) @ mount.rotation.T
    xn, yn = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
    limits = [_reach(xn, cx, size[0] - 1, margin), _reach(yn, cy, size[1] - 1, margin)]
    f = float(min(limits))
    k1, k2, p1, p2, k3 = (float(k) for k in distortion)
    return Lens(f, f, cx, cy, k1, k2, p1, p2, k3, size[0], size[1])


def _reach(n: np.ndarray, c: float, last: float, margin: float) -> float:
    """The largest f with margin ≤ f n + c ≤ last − margin for every n."""
    high = [(last - margin - c) / a for a in n if a > 0]
    low = [(margin - c) / a for a in n if a < 0]
    return min(high + low)


# -- light sources: discs of light, sampled, then spread by the optics ----------------------


@dataclass(frozen=True)
class Light:
    """A horizontal disc of light: its centre (floor metres, height z), its radiance (the
    grey level of a fully covered, unblurred pixel), its radius, and the motion smear — the
    disc swept `smear` metres along `heading` (radians from x) during the exposure, centred
    on (x, y)."""

    x: float
    y: float
    z: float
    radiance: float
    radius: float = LED_RADIUS
    smear: float = 0.0
    heading: float = 0.0


def imaged(
    camera: Pinhole, lights: list[Light], imaging: Imaging
) -> list[tuple[int, int, np.ndarray]]:
    """Each light in view as the sensor records it (before vignetting and noise): (v0, u0,
    patch), the patch's top-left pixel and its pixels' values, all patches of one size.

    The disc is sampled forward: RINGS × SPOKES points on equal-area rings (their centroid
    is the disc's centre, their second moment the disc's), at SMEAR_STEPS instants of the
    exposure when it moves, each projected by the camera and carrying radiance × the image
    area it stands for (its share of the disc × the projection's local Jacobian). Each sample
    is spread by the PSF and integrated over each pixel's square (the Gaussian convolved with
    the pixel's box), so a disc smaller than a pixel keeps its sub-pixel position; the share
    `glow` is spread from the light's centroid by the wide glow instead."""
    if not lights:
        return []
    a = np.array([(s.x, s.y, s.z, s.radius, s.smear, s.heading, s.radiance) for s in lights])
    uv, weight = _samples(camera, a)
    centre = camera.project(a[:, :3])
    shown = np.isfinite(uv).all(axis=(1, 2)) & np.isfinite(centre).all(axis=1)
    uv, weight, middle = uv[shown], weight[shown], np.floor(centre[shown] + 0.5)
    if not len(uv):
        return []
    half = math.ceil(float(np.abs(uv - middle[:, None, :]).max()) + 0.5)
    near = _half(imaging.psf) + 1 + half  # the PSF's patch: this many pixels a side
    far = max(near, _half(imaging.glow_sigma) + 1 + half) if imaging.glow > 0 else near
    patch = _spread(uv - (middle - near)[:, None, :], weight, imaging.psf, 2 * near + 1)
    if imaging.glow > 0:
        total = weight.sum(axis=1)
        mean = (uv * weight[:, :, None]).sum(axis=1) / np.maximum(total, 1e-300)[:, None]
        offset = (mean - (middle - far))[:, None, :]
        glow = imaging.glow * _spread(offset, total[:, None], imaging.glow_sigma, 2 * far + 1)
        inner = slice(far - near, far + near + 1)
        glow[:, inner, inner] += (1.0 - imaging.glow) * patch
        patch = glow
    corners = (middle - far).astype(int)
    lens, size = camera.lens, 2 * far + 1
    return [
        (int(v0), int(u0), p.astype(np.float32))
        for (u0, v0), p in zip(corners, patch, strict=True)
        if u0 < lens.width and v0 < lens.height and u0 + size > 0 and v0 + size > 0
    ]


RINGS, SPOKES = 4, 12  # a still disc's light samples: 48 of equal area
MOVING = 2, 8  # a moving one's, at each of SMEAR_STEPS instants of the exposure
SMEAR_STEPS = 8


def _samples(camera: Pinhole, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lights' samples (rows of `a`: x, y, z, radius, smear, heading, radiance): their
    pixels (n, m, 2) and light (n, m), grey levels × pixels."""
    moving = bool((a[:, 4] > 0).any())
    disc = _disc(*(MOVING if moving else (RINGS, SPOKES)))
    steps = SMEAR_STEPS if moving else 1
    instants = (np.arange(steps) + 0.5) / steps - 0.5
    along = np.column_stack([np.cos(a[:, 5]), np.sin(a[:, 5])])
    moved = (a[:, 4, None] * instants[None, :])[:, :, None] * along[:, None, :]  # (n, t, 2)
    xy = a[:, None, None, :2] + moved[:, :, None, :] + a[:, 3, None, None, None] * disc
    xy = xy.reshape(len(a), -1, 2)
    z = np.broadcast_to(a[:, None, 2:3], (*xy.shape[:2], 1))
    flat = np.concatenate([xy, z], -1).reshape(-1, 3)
    uv = camera.project(flat)
    h = 1e-6  # metres: the Jacobian by central differences
    ex, ey = np.array([h, 0.0, 0.0]), np.array([0.0, h, 0.0])
    dx = camera.project(flat + ex) - camera.project(flat - ex)
    dy = camera.project(flat + ey) - camera.project(flat - ey)
    jacobian = np.abs(dx[:, 0] * dy[:, 1] - dx[:, 1] * dy[:, 0]) / (4 * h * h)  # px² per m²
    share = math.pi * a[:, 3] ** 2 / (len(disc) * steps)  # m² a sample stands for
    weight = a[:, 6, None] * share[:, None] * jacobian.reshape(len(a), -1)
    return uv.reshape(len(a), -1, 2), weight


def _disc(rings: int, spokes: int) -> np.ndarray:
    """Points on the unit disc, each standing for an equal share of its area: `spokes` on
    each of `rings` rings of equal area, every other ring turned half a step. Their mean is
    the centre and their mean squared radius ½, as the disc's."""
    radius = np.sqrt((np.arange(rings) + 0.5) / rings)
    turn = 2 * math.pi * (np.arange(spokes)[None, :] + 0.5 * np.arange(rings)[:, None]) / spokes
    disc = np.stack([radius[:, None] * np.cos(turn), radius[:, None] * np.sin(turn)], -1)
    return disc.reshape(-1, 2)


def _spread(uv: np.ndarray, weight: np.ndarray, sigma: float, size: int) -> np.ndarray:
    """Point lights (n, m) at pixels uv (n, m, 2) of size × size patches through a Gaussian
    PSF of σ and each pixel's square: separable, the share Φ((d + ½)/σ) − Φ((d − ½)/σ) along
    each axis for a pixel whose centre is d away (the box alone when σ = 0)."""
    across = _pixel_response(uv[:, :, 0], sigma, size)  # (n, m, size)
    down = _pixel_response(uv[:, :, 1], sigma, size)
    return np.matmul((down * weight[:, :, None]).transpose(0, 2, 1), across)


def _pixel_response(d: np.ndarray, sigma: float, size: int) -> np.ndarray:
    """For points at positions d (…, in pixels along one axis of a patch), the share of each
    one's light falling on each of the patch's `size` pixels (…, size)."""
    edges = np.arange(size + 1) - 0.5
    if sigma <= 0:
        return np.diff((edges >= d[..., None]).astype(np.float64), axis=-1)
    scaled = ((edges - d[..., None]) / (sigma * math.sqrt(2.0))).astype(np.float32)
    cumulative = _erf(scaled).astype(np.float64)
    return 0.5 * np.diff(cumulative, axis=-1)


def _erf(x: np.ndarray) -> np.ndarray:
    """The error function (Abramowitz and Stegun 7.1.26: within 1.5e-7)."""
    t = 1.0 / (1.0 + 0.3275911 * np.abs(x))
    poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * -1.453152027)))
    poly = poly + t**5 * 1.061405429
    return np.sign(x) * (1.0 - poly * np.exp(-x * x))


def radiance_for(camera: Pinhole, imaging: Imaging, rise: float) -> float:
    """The LED radiance whose image, through `imaging`'s optics, peaks `rise` grey levels
    above its surroundings when centred on the pixel nearest the principal point."""
    u, v = round(camera.lens.cx), round(camera.lens.cy)
    x, y, _ = camera.floor_at(np.array([u]), np.array([v]), LED_HEIGHT)[0]
    light = Light(x, y, LED_HEIGHT, 1.0, smear=imaging.smear)
    ((_, _, patch),) = imaged(camera, [light], imaging)
    return rise / float(patch.max())


# -- pixels, windows, supersampling ----------------------------------------------------------


def _half(sigma: float) -> int:
    return math.ceil(4 * sigma)


def _blur(image: np.ndarray, sigma: float, border: int = cv2.BORDER_REPLICATE) -> np.ndarray:
    if sigma <= 0:
        return image.copy()
    k = 2 * _half(sigma) + 1
    return cv2.GaussianBlur(image, (k, k), sigma, sigmaY=sigma, borderType=border)


def _box(points: np.ndarray, lens: Lens, pad: int) -> tuple[int, int, int, int] | None:
    """The pixels (v0, v1, u0, u1, ends exclusive) whose squares meet the bounding box of
    pixel points, grown by `pad`, clipped to the frame; None if nothing is left."""
    if not np.isfinite(points).all():
        return None
    u0 = max(0, math.floor(points[:, 0].min() + 0.5) - pad)
    u1 = min(lens.width, math.floor(points[:, 0].max() + 0.5) + pad + 1)
    v0 = max(0, math.floor(points[:, 1].min() + 0.5) - pad)
    v1 = min(lens.height, math.floor(points[:, 1].max() + 0.5) + pad + 1)
    if u0 >= u1 or v0 >= v1:
        return None
    return v0, v1, u0, u1


def _grown(box: tuple[int, int, int, int], by: int, lens: Lens) -> tuple[int, int, int, int]:
    v0, v1, u0, u1 = box
    return max(0, v0 - by), min(lens.height, v1 + by), max(0, u0 - by), min(lens.width, u1 + by)


def _slices(box: tuple[int, int, int, int]) -> tuple[slice, slice]:
    return slice(box[0], box[1]), slice(box[2], box[3])


def pixel_grid(lens: Lens) -> tuple[np.ndarray, np.ndarray]:
    """Undistorted normalised coordinates (xn, yn) of every pixel centre, (height, width)
    arrays. Without distortion they are exact (and read-only broadcast views); with it,
    Newton's method runs on every COARSE-th pixel and 4-point Lagrange interpolation fills in
    between (off by about 1e-9, a millionth of a pixel, where distortion is smooth)."""
    u = np.arange(lens.width, dtype=np.float64)
    v = np.arange(lens.height, dtype=np.float64)
    shape = (lens.height, lens.width)
    if not lens.distorted:
        xn, yn = (u - lens.cx) / lens.fx, (v - lens.cy) / lens.fy
        return np.broadcast_to(xn[None, :], shape), np.broadcast_to(yn[:, None], shape)
    nodes_u = COARSE * np.arange(-1, (lens.width - 1) // COARSE + 3, dtype=np.float64)
    nodes_v = COARSE * np.arange(-1, (lens.height - 1) // COARSE + 3, dtype=np.float64)
    gu, gv = np.meshgrid(nodes_u, nodes_v)
    coarse = lens.normalized(gu, gv)
    across, down = _lagrange(u), _lagrange(v)
    return tuple(_interpolated(c, across, down) for c in coarse)  # type: ignore[return-value]


COARSE = 8  # pixels between the nodes where the distorted grid is solved exactly


def _lagrange(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For points on a line, the 4 nodes (indices into −COARSE, 0, COARSE, …) around each
    and their cubic Lagrange weights: (index (n, 4), weight (n, 4))."""
    cell = np.floor(points / COARSE)
    s = (points / COARSE - cell)[:, None]
    weight = np.hstack([
        -s * (s - 1) * (s - 2) / 6,
        (s + 1) * (s - 1) * (s - 2) / 2,
        -(s + 1) * s * (s - 2) / 2,
        (s + 1) * s * (s - 1) / 6,
    ])  # fmt: skip
    index = cell.astype(np.intp)[:, None] + np.arange(4)  # node k sits at (k − 1) COARSE
    return index, weight


def _interpolated(
    coarse: np.ndarray, across: tuple[np.ndarray, np.ndarray], down: tuple[np.ndarray, np.ndarray]
) -> np.ndarray:
    """The coarse grid interpolated along its rows, then its columns."""
    rows = sum(coarse[:, across[0][:, j]] * across[1][:, j] for j in range(4))
    return sum(rows[down[0][:, j], :] * down[1][:, j, None] for j in range(4))


def _subsampled(
    xn: np.ndarray,
    yn: np.ndarray,
    iu: np.ndarray,
    iv: np.ndarray,
    n: int,
    value: Callable[[np.ndarray, np.ndarray], np.ndarray],
) -> np.ndarray:
    """Each pixel (iu, iv)'s mean of `value` (a function of undistorted normalised
    coordinates) over n × n sub-pixel centres, their coordinates from the pixel-centre grid
    (xn, yn) and its local slopes (central differences): exact without distortion, off by
    ~1e-4 px with it."""
    offsets = (np.arange(n) + 0.5) / n - 0.5
    du = np.tile(offsets, n)[None, :]  # u varies fastest
    dv = np.repeat(offsets, n)[None, :]
    left, right = np.maximum(iu - 1, 0), np.minimum(iu + 1, xn.shape[1] - 1)
    up, down = np.maximum(iv - 1, 0), np.minimum(iv + 1, xn.shape[0] - 1)

    def at(grid: np.ndarray) -> np.ndarray:
        along = ((grid[iv, right] - grid[iv, left]) / (right - left))[:, None]
        across = ((grid[down, iu] - grid[up, iu]) / (down - up))[:, None]
        return (grid[iv, iu][:, None] + along * du + across * dv).ravel()

    return value(at(xn), at(yn)).reshape(len(iu), n * n).mean(axis=1)


def _edges(labels: np.ndarray) -> np.ndarray:
    """Pixels with a neighbour (of eight) of another label."""
    kernel = np.ones((3, 3), np.uint8)
    return cv2.dilate(labels, kernel) != cv2.erode(labels, kernel)


def _antialiased(xn: np.ndarray, yn: np.ndarray, shade: Shade) -> np.ndarray:
    """An image from `shade` (undistorted normalised coordinates → labels, grey levels), taken
    at pixel centres (xn, yn) and supersampled where labels change."""
    labels, values = shade(xn, yn)
    iv, iu = np.nonzero(_edges(labels))
    values[iv, iu] = _subsampled(xn, yn, iu, iv, EDGE_SUBPIXELS, lambda a, b: shade(a, b)[1])
    return values


# -- the camera over the floor ---------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Board:
    """A shot of a printed checkerboard: the image, the true pixels of its inner corners (row
    by row of the pattern, as `objects`), the corners on the board (metres, z = 0) and the
    board's pose in camera coordinates (OpenCV's rvec, tvec: board → camera)."""

    image: np.ndarray
    corners: np.ndarray
    objects: np.ndarray
    rvec: np.ndarray
    tvec: np.ndarray


class Optics:
    """The ceiling camera of one setup over one map: the empty floor, frames with robots,
    marked floor points and checkerboard shots. The static floor is rendered once."""

    def __init__(self, truth: np.ndarray, setup: Setup | None = None, seed: int = 0) -> None:
        self.truth = truth
        self.setup = setup if setup is not None else CONDITIONS["nominal"].setup(truth)
        self.camera = self.setup.camera
        self.random = np.random.default_rng(seed)
        lens = self.setup.lens
        self._xn, self._yn = pixel_grid(lens)
        cos = 1.0 / np.sqrt(1.0 + self._xn**2 + self._yn**2)
        self._vignette = (cos ** (4.0 * self.setup.imaging.vignetting)).astype(np.float32)
        self._sharp = _antialiased(self._xn, self._yn, self._shade).astype(np.float32)
        self._background = _blur(self._sharp, self.setup.imaging.psf) * self._vignette

    @property
    def nadir(self) -> tuple[float, float]:
        """The floor point under the lens."""
        return self.setup.mount.x0, self.setup.mount.y0

    @property
    def height(self) -> float:
        """The lens's height above the floor, metres."""
        return self.setup.mount.height

    def empty(self) -> np.ndarray:
        """The floor without robots or reflections, with its own noise."""
        return self._finish(self._background)

    def frame(self, robots: list[Seen]) -> np.ndarray:
        """A frame of the floor with these robots and their lit LEDs, and the setup's
        reflections at random floor points."""
        image = self._background.copy()
        if robots:
            sharp = self._sharp.copy()
            boxes = [box for robot in robots if (box := self._body(sharp, robot)) is not None]
            for box in boxes:
                self._reblur(sharp, image, box)
        self._shine(image, self._lights(robots))
        return self._finish(image)

    def clicked(
        self, n: int = 8, jitter: float = 0.3, rng: np.random.Generator | None = None
    ) -> list[tuple[float, float, float, float]]:
        """What a person marking floor points gets: (u, v, x, y) for the floor's four corners
        and n − 4 corners of black strips (as many as there are, if fewer), projected by the
        true camera at z = 0, each pixel off by up to ±jitter in u and in v."""
        rng = rng if rng is not None else self.random
        rows, cols = self.truth.shape
        marks = [(0, 0), (rows, 0), (rows, cols), (0, cols)]
        others = [c for c in strip_corners(self.truth) if c not in marks]
        if others and n > 4:
            picked = rng.choice(len(others), size=min(n - 4, len(others)), replace=False)
            marks += [others[i] for i in picked]
        floor = np.array([(r * CELL, c * CELL, 0.0) for r, c in marks])
        uv = self.camera.project(floor) + rng.uniform(-jitter, jitter, (len(marks), 2))
        return [
            (float(u), float(v), float(x), float(y))
            for (u, v), (x, y, _) in zip(uv, floor, strict=True)
        ]

    def checkerboard(
        self,
        pattern: tuple[int, int] = (9, 6),
        square: float = 0.025,
        rng: np.random.Generator | None = None,
        pose: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Board:
        """A printed checkerboard (`pattern` inner corners, columns × rows as OpenCV counts
        them, `square` metres, a square's width of white margin) held in front of the lens:
        at `pose` (R, t: board → camera), or at a random one — 0.4 to 1.5 m away, tilted up
        to 30°, turned any way, wholly in view. Through this lens, its blur, vignetting and
        noise."""
        rng = rng if rng is not None else self.random
        lens = self.setup.lens
        rotation, t = pose if pose is not None else board_pose(lens, pattern, square, rng)
        shade = _board_shade(rotation, t, pattern, square)
        sharp = _antialiased(self._xn, self._yn, shade).astype(np.float32)
        image = _blur(sharp, self.setup.imaging.psf) * self._vignette
        cols, rows = pattern
        objects = np.array(
            [(i * square, j * square, 0.0) for j in range(rows) for i in range(cols)]
        )
        corners = lens.pixels(objects @ rotation.T + t)
        rvec = cv2.Rodrigues(rotation)[0].ravel()
        return Board(self._finish(image), corners, objects, rvec, np.asarray(t, dtype=float))

    # -- the static floor

    def _shade(self, xn: np.ndarray, yn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Labels (0 beyond the arena, 1 floor, 2 strip) and grey levels, lit, at z = 0."""
        im = self.setup.imaging
        x, y = self.camera.hit(xn, yn, 0.0)
        rows, cols = self.truth.shape
        r, c = np.floor(x / CELL), np.floor(y / CELL)  # NaN (no hit) compares False below
        on = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
        cell = np.where(on, r * cols + c, 0).astype(np.intp)
        labels = on.astype(np.uint8) + (on & (self.truth.ravel()[cell] != FREE))
        levels = np.array([im.surround, im.floor, im.strip], dtype=np.float32)[labels]
        if im.ramp:
            levels *= self._light(x, y)
        return labels, levels

    def _light(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The lighting ramp: 1 at one side of the floor, 1 − ramp at the other."""
        im = self.setup.imaging
        if not im.ramp:
            return np.ones(np.shape(x))
        a = math.radians(im.ramp_angle)
        rows, cols = floor_size(self.truth)
        ends = [xx * math.cos(a) + yy * math.sin(a) for xx in (0, rows) for yy in (0, cols)]
        along = np.nan_to_num(x) * math.cos(a) + np.nan_to_num(y) * math.sin(a) - min(ends)
        return 1.0 - im.ramp * np.clip(along / (max(ends) - min(ends)), 0.0, 1.0)

    # -- a frame's parts

    def _body(self, sharp: np.ndarray, robot: Seen) -> tuple[int, int, int, int] | None:
        """Paint the robot's body, a dark cylinder of RADIUS from the floor to BODY_TOP (its
        top and, seen obliquely, its side), into the sharp scene; its box. A pixel sees the
        body when its ray, between the two heights, passes within RADIUS of the axis; the
        edge is antialiased by that distance in pixels (a linear ramp)."""
        angles = np.linspace(0, 2 * math.pi, 24, endpoint=False)
        rim = np.column_stack(
            [robot.x + RADIUS * np.cos(angles), robot.y + RADIUS * np.sin(angles)]
        )
        ends = np.vstack([np.column_stack([rim, np.full(24, z)]) for z in (0.0, BODY_TOP)])
        box = _box(self.camera.project(ends), self.setup.lens, 2)
        if box is None:
            return None
        window = _slices(box)
        xn, yn = self._xn[window], self._yn[window]
        x1, y1 = self.camera.hit(xn, yn, BODY_TOP)
        x0, y0 = self.camera.hit(xn, yn, 0.0)
        if x1.shape[1] < 2 or not (np.isfinite(x0).all() and np.isfinite(x1).all()):
            return None
        pixel = float(np.hypot(np.diff(x1, axis=1), np.diff(y1, axis=1)).mean())  # metres
        distance = _to_segment(robot.x - x1, robot.y - y1, x0 - x1, y0 - y1)
        cover = np.clip(0.5 - (distance - RADIUS) / pixel, 0.0, 1.0)
        level = self.setup.imaging.body * float(self._light(np.array(robot.x), np.array(robot.y)))
        sharp[window] = sharp[window] * (1.0 - cover) + level * cover
        return box

    def _reblur(self, sharp: np.ndarray, image: np.ndarray, box: tuple[int, int, int, int]):
        """Blur the sharp scene again where `box` changed it, into `image`."""
        lens, sigma = self.setup.lens, self.setup.imaging.psf
        k = _half(sigma)
        outer, inner = _grown(box, 2 * k, lens), _grown(box, k, lens)
        blurred = _blur(sharp[_slices(outer)], sigma)
        crop = (
            slice(inner[0] - outer[0], inner[1] - outer[0]),
            slice(inner[2] - outer[2], inner[3] - outer[2]),
        )
        image[_slices(inner)] = blurred[crop] * self._vignette[_slices(inner)]

    def _lights(self, robots: list[Seen]) -> list[Light]:
        """The frame's light sources: every lit front LED, and the reflections."""
        im = self.setup.imaging
        lights = [
            Light(lx, ly, LED_HEIGHT, im.led, smear=im.smear, heading=robot.theta)
            for robot in robots
            for (lx, ly), on in zip(
                front_leds(robot.x, robot.y, robot.theta, LED_RING), robot.leds, strict=True
            )
            if on
        ]
        radiance = im.led if im.reflection is None else im.reflection
        return lights + [
            Light(x, y, 0.0, radiance, radius=im.reflection_radius)
            for x, y in self._spots(robots, im.reflections)
        ]

    def _shine(self, image: np.ndarray, lights: list[Light]) -> None:
        """Add light sources, through the optics and the vignetting, to the image."""
        for v0, u0, light in imaged(self.camera, lights, self.setup.imaging):
            size = light.shape[0]
            box = _grown((v0, v0 + size, u0, u0 + size), 0, self.setup.lens)
            if box[0] >= box[1] or box[2] >= box[3]:
                continue
            part = light[box[0] - v0 : box[1] - v0, box[2] - u0 : box[3] - u0]
            image[_slices(box)] += part * self._vignette[_slices(box)]

    def _spots(self, robots: list[Seen], count: int) -> list[tuple[float, float]]:
        """`count` random floor points off every robot's body."""
        rows, cols = floor_size(self.truth)
        found: list[tuple[float, float]] = []
        for _ in range(100 * count):
            if len(found) == count:
                break
            x, y = float(self.random.uniform(0, rows)), float(self.random.uniform(0, cols))
            if all(math.hypot(x - r.x, y - r.y) > RADIUS + 0.01 for r in robots):
                found.append((x, y))
        return found

    def _finish(self, image: np.ndarray) -> np.ndarray:
        """Sensor noise, saturation, 8 bits (rounded); `image` is left as it was."""
        im = self.setup.imaging
        if im.noise > 0 or im.shot > 0:
            noise = np.empty_like(image)
            cv2.setRNGSeed(int(self.random.integers(1, 2**31)))  # a fresh draw, reproducible
            cv2.randn(noise, 0.0, 1.0)  # type: ignore[call-overload]
            if im.shot > 0:
                spread_ = cv2.sqrt(cv2.max(image, 0.0) * im.shot + im.noise**2)
                image = cv2.add(image, cv2.multiply(noise, spread_))
            else:
                image = cv2.scaleAdd(noise, im.noise, image)
        return cv2.convertScaleAbs(cv2.max(image, 0.0))  # rounds and saturates at 255


def _to_segment(px: np.ndarray, py: np.ndarray, dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """The distance from points p to segments from the origin to d (all relative)."""
    length2 = np.maximum(dx * dx + dy * dy, 1e-30)
    t = np.clip((px * dx + py * dy) / length2, 0.0, 1.0)
    return np.hypot(px - t * dx, py - t * dy)


def strip_corners(truth: np.ndarray) -> list[tuple[int, int]]:
    """Grid vertices (row, column, in cells) at a corner of a black strip: one or three of
    the four cells around them are obstacles (outside the map counts as free)."""
    dark = np.pad(truth != FREE, 1).astype(np.int8)
    count = dark[:-1, :-1] + dark[:-1, 1:] + dark[1:, :-1] + dark[1:, 1:]
    return [(int(r), int(c)) for r, c in np.argwhere((count == 1) | (count == 3))]


# -- the checkerboard ------------------------------------------------------------------------

PAPER = 220.0  # the board's white
INK = 25.0  # its black squares
ROOM = 100.0  # behind the board


def board_pose(
    lens: Lens,
    pattern: tuple[int, int],
    square: float,
    rng: np.random.Generator,
    distance: tuple[float, float] = (0.4, 1.5),
    tilt: float = 30.0,
) -> tuple[np.ndarray, np.ndarray]:
    """A random pose (R, t: board → camera) of a checkerboard `distance` metres from the
    lens, tilted up to `tilt` degrees about a random axis in its plane, turned any way about
    its normal, the whole sheet at least 10 px inside the frame."""
    cols, rows = pattern
    lo, hi = -2 * square, (np.array([cols, rows]) + 1) * square
    sheet = np.array([(lo, lo, 0), (hi[0], lo, 0), (hi[0], hi[1], 0), (lo, hi[1], 0)], float)
    middle = sheet.mean(axis=0)
    for _ in range(1000):
        u = rng.uniform(0.3, 0.7) * lens.width
        v = rng.uniform(0.3, 0.7) * lens.height
        xn, yn = lens.normalized(np.array([u]), np.array([v]))
        ray = np.array([xn[0], yn[0], 1.0])
        centre = rng.uniform(*distance) * ray / np.linalg.norm(ray)
        axis = rng.uniform(0, 2 * math.pi)
        lean = math.radians(rng.uniform(0, tilt))
        turn = cv2.Rodrigues(lean * np.array([math.cos(axis), math.sin(axis), 0.0]))[0]
        rotation = turn @ _rz(float(rng.uniform(-180, 180)))
        t = centre - rotation @ middle
        seen = sheet @ rotation.T + t
        if (seen[:, 2] <= 0.05).any():
            continue
        px = lens.pixels(seen)
        if (px.min(axis=0) >= 10).all() and (
            px.max(axis=0) <= [lens.width - 11, lens.height - 11]
        ).all():
            return rotation, t
    raise ValueError("no checkerboard pose fits this frame")


#: where `spread_board_poses` holds the board, as shares of the frame's width and height: the
#: corners, the edges' middles and the centre (a 3 × 3 grid, row by row), then between — as
#: a person calibrating a lens is told to
BOARD_SPOTS = [(a, b) for b in (0.14, 0.5, 0.86) for a in (0.12, 0.5, 0.88)]
BOARD_SPOTS += [(0.3, 0.3), (0.7, 0.3), (0.3, 0.7), (0.7, 0.7), (0.12, 0.3), (0.88, 0.7)]
#: which of them fewer shots keep first: the four corners, the centre, the edges' middles
_SPOT_PRIORITY = [0, 2, 6, 8, 4, 1, 7, 3, 5, 9, 12, 10, 11, 13, 14]


def spread_board_poses(
    lens: Lens,
    pattern: tuple[int, int],
    square: float,
    n: int,
    rng: np.random.Generator,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """`n` board poses (R, t: board → camera) spread over the whole frame, its corners
    first — what a lens fit must be measured on (`board_pose` keeps the board near the
    frame's middle, so its shots never reach the corners). Each holds the board's middle
    near one of BOARD_SPOTS (±4 % of the frame), 0.45–1.3 m from the lens, tilted 10–35°,
    turned any way, the whole sheet at least 10 px inside the frame. Up to 15 poses use
    distinct spots (fewer: the corners, the centre and the edges' middles first), taken in
    BOARD_SPOTS' order; more go round the spots again."""
    chosen = sorted(_SPOT_PRIORITY[: min(n, len(BOARD_SPOTS))])
    spots = [BOARD_SPOTS[i] for i in chosen]
    spots += [BOARD_SPOTS[i % len(BOARD_SPOTS)] for i in range(max(0, n - len(spots)))]
    return [_board_pose_at(lens, pattern, square, spot, rng) for spot in spots]


def _board_pose_at(
    lens: Lens,
    pattern: tuple[int, int],
    square: float,
    spot: tuple[float, float],
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    cols, rows = pattern
    lo, hi = -2 * square, (np.array([cols, rows]) + 1) * square
    sheet = np.array([(lo, lo, 0), (hi[0], lo, 0), (hi[0], hi[1], 0), (lo, hi[1], 0)], float)
    middle = sheet.mean(axis=0)
    for _ in range(2000):
        u = (spot[0] + rng.uniform(-0.04, 0.04)) * lens.width
        v = (spot[1] + rng.uniform(-0.04, 0.04)) * lens.height
        xn, yn = lens.normalized(np.array([u]), np.array([v]))
        ray = np.array([xn[0], yn[0], 1.0])
        place = rng.uniform(0.45, 1.3) * ray / np.linalg.norm(ray)
        axis, lean = rng.uniform(0, 2 * math.pi), math.radians(rng.uniform(10, 35))
        tilt = cv2.Rodrigues(lean * np.array([math.cos(axis), math.sin(axis), 0.0]))[0]
        rotation = tilt @ _rz(math.degrees(rng.uniform(-math.pi, math.pi)))
        t = place - rotation @ middle
        seen = sheet @ rotation.T + t
        if (seen[:, 2] <= 0.05).any():
            continue
        px = lens.pixels(seen)
        inside = (px.min(axis=0) >= 10) & (px.max(axis=0) <= [lens.width - 11, lens.height - 11])
        if inside.all():
            return rotation, t
    raise ValueError(f"no checkerboard pose near {spot} fits this frame")


def _board_shade(
    rotation: np.ndarray, t: np.ndarray, pattern: tuple[int, int], square: float
) -> Shade:
    """Undistorted normalised coordinates → labels (0 room, 1 paper, 2 ink) and grey levels
    of a board at pose (R, t); the sheet has a square's width of white around the squares."""
    normal = rotation[:, 2]
    reach = normal @ t
    cols, rows = pattern

    def shade(xn: np.ndarray, yn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        facing = normal[0] * xn + normal[1] * yn + normal[2]
        with np.errstate(divide="ignore", invalid="ignore"):
            depth = np.where(facing != 0, reach / facing, -1.0)
        px, py, pz = depth * xn - t[0], depth * yn - t[1], depth - t[2]
        bx = rotation[0, 0] * px + rotation[1, 0] * py + rotation[2, 0] * pz
        by = rotation[0, 1] * px + rotation[1, 1] * py + rotation[2, 1] * pz
        a, b = np.floor(bx / square), np.floor(by / square)
        sheet = (depth > 0) & (a >= -2) & (a <= cols) & (b >= -2) & (b <= rows)
        ink = sheet & (a >= -1) & (a < cols) & (b >= -1) & (b < rows) & ((a + b) % 2 == 0)
        labels = np.where(ink, 2, np.where(sheet, 1, 0)).astype(np.uint8)
        return labels, np.array([ROOM, PAPER, INK])[labels]

    return shade


# -- named conditions ------------------------------------------------------------------------


@dataclass(frozen=True)
class Condition:
    """A way a real camera can be: mounted askew or not, its lens, its light. `setup(truth)`
    makes the Setup for a map: the lens at `height` over the floor's centre moved by
    `offset`, the focal length the longest that fits the floor in the frame (`fitted`), and
    the LEDs' radiance such that, centred on a pixel at the principal point, their blurred
    peak rises `rise` grey levels above the robot's top (so a blur spreads the same peak's
    worth of light, and `rise` above 255 saturates)."""

    offset: tuple[float, float] = (0.0, 0.0)  # metres, the lens off the floor's centre
    height: float = LENS_HEIGHT
    tilt: float = 0.0  # degrees
    yaw: float = 0.0
    roll: float = 0.0
    principal: tuple[float, float] = (0.0, 0.0)  # pixels off the frame's centre
    distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    rise: float = 400.0  # grey levels: the nominal LED saturates its brightest pixels
    imaging: Imaging = field(default_factory=Imaging)

    def setup(self, truth: np.ndarray) -> Setup:
        floor = floor_size(truth)
        mount = Mount(
            floor[0] / 2 + self.offset[0], floor[1] / 2 + self.offset[1], self.height,
            self.tilt, self.yaw, self.roll,
        )  # fmt: skip
        lens = fitted(floor, mount, principal=self.principal, distortion=self.distortion)
        led = radiance_for(Pinhole(lens, mount), self.imaging, self.rise)
        return Setup(lens, mount, replace(self.imaging, led=led))


_ASKEW = Condition(offset=(0.06, -0.045), tilt=1.0, yaw=1.0, roll=1.5)
_BARREL = (-0.15, 0.05, 0.0, 0.0, 0.0)  # pulls the frame's corners in by about 50 px
_EVERYTHING = replace(
    _ASKEW,
    principal=(32.0, -24.0),
    imaging=Imaging(
        psf=2.0, glow=0.1, smear=0.0015, vignetting=1.0, ramp=0.3, noise=5.0, shot=0.02,
        reflections=3,
    ),
)  # fmt: skip

CONDITIONS: dict[str, Condition] = {
    "nominal": Condition(),
    "dim": Condition(rise=Imaging().floor - Imaging().body),  # on the body, up to the floor
    "saturated": Condition(rise=2500.0, imaging=Imaging(glow=0.15, glow_sigma=5.0)),
    "blurred": Condition(imaging=Imaging(psf=2.0)),
    "askew": _ASKEW,
    "principal": Condition(principal=(32.0, -24.0)),
    "vignetting": Condition(imaging=Imaging(vignetting=1.0, ramp=0.3)),
    "noisy": Condition(imaging=Imaging(noise=5.0, shot=0.02)),
    "smear": Condition(imaging=Imaging(smear=0.0015)),
    "reflections": Condition(imaging=Imaging(reflections=3)),
    "distorted": Condition(distortion=_BARREL),
    "everything": _EVERYTHING,  # all but distortion (and dim, saturated: one brightness)
    "everything-distorted": replace(_EVERYTHING, distortion=_BARREL),
}
