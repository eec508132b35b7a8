"""The rendered ceiling camera: grayscale frames of the floor as the lab's camera saw it.

The light floor, the black obstacle strips (the map's obstacle cells), the lab's grey floor
beyond the arena, a grey disc per robot
body, and each robot's three front LEDs (A ahead, B and C at ±45° on the ring) as Gaussian
blobs h above the floor, so perspective pushes them outward. Sensor noise, uneven lighting
(a brightness ramp across the frame), reflections (false bright spots) and a blocked LED are
optional. `empty()` is the empty-floor frame the detector subtracts. Pure numpy, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from base.camera import Camera
from base.epuck import LED_HEIGHT, LED_RING, RADIUS, front_leds
from base.floor import CELL
from base.grid import FREE

FLOOR = 170.0  # grey levels
STRIP = 25.0
SURROUND = 110.0  # the lab's floor beyond the arena: darker than the arena's, lighter than a strip
BODY = 95.0
LED_PEAK = 230.0
LED_SIGMA = 1.6  # pixels
BODY_HEIGHT = 0.05  # the top of the body, metres
NOISE_BANK = 6


@dataclass(frozen=True)
class Seen:
    """A robot as the camera sees it: where, which way, and which front LEDs shine."""

    x: float
    y: float
    theta: float
    leds: tuple[bool, bool, bool] = (True, True, True)  # A, B, C


@dataclass
class Renderer:
    camera: Camera
    truth: np.ndarray
    noise: float = 2.0  # σ of the sensor noise, grey levels
    lighting: float = 0.0  # the brightness ramp's depth across the frame (0: even)
    reflections: list[tuple[float, float]] = field(default_factory=list)  # floor points
    seed: int = 0

    def __post_init__(self) -> None:
        self.random = np.random.default_rng(self.seed)
        self._bank: list[np.ndarray] = []
        self._frames = 0
        cam = self.camera
        self.v, self.u = np.mgrid[0 : cam.height_px, 0 : cam.width_px].astype(np.float32)
        x, y = cam.floor_point(self.u, self.v)
        rows, cols = self.truth.shape
        r = np.clip((x / CELL).astype(int), 0, rows - 1)
        c = np.clip((y / CELL).astype(int), 0, cols - 1)
        off = (x < 0) | (y < 0) | (x >= rows * CELL) | (y >= cols * CELL)
        base = np.where(self.truth[r, c] != FREE, STRIP, FLOOR)
        base = np.where(off, SURROUND, base).astype(np.float32)
        if self.lighting:
            base *= 1.0 - self.lighting * (self.u / cam.width_px)
        self.base = base

    def _finish(self, image: np.ndarray) -> np.ndarray:
        if self.noise:  # a bank of noise fields, drawn once: drawing one per frame cost 12 ms
            if not self._bank:
                shape = image.shape
                self._bank = [
                    self.random.normal(0.0, self.noise, shape).astype(np.float32)
                    for _ in range(NOISE_BANK)
                ]
            self._frames += 1
            field_ = self._bank[self._frames % NOISE_BANK]
            shift = int(self.random.integers(0, image.shape[1]))  # and rolled: never twice alike
            image += np.roll(field_, shift, axis=1)
        return np.clip(image, 0, 255).astype(np.uint8)

    def empty(self) -> np.ndarray:
        return self._finish(self.base.copy())

    def frame(self, robots: list[Seen]) -> np.ndarray:
        image = self.base.copy()
        cam = self.camera
        scale = cam.pixels_per_metre * cam.height / (cam.height - BODY_HEIGHT)
        body_px = RADIUS * scale
        for robot in robots:
            cu, cv = cam.project(robot.x, robot.y, BODY_HEIGHT)
            self._disc(image, float(cu), float(cv), body_px, BODY)
        for robot in robots:
            for (lx, ly), on in zip(
                front_leds(robot.x, robot.y, robot.theta, LED_RING), robot.leds, strict=True
            ):
                if on:
                    u, v = cam.project(lx, ly, LED_HEIGHT)
                    self._blob(image, float(u), float(v), LED_PEAK)
        for rx, ry in self.reflections:
            u, v = cam.project(rx, ry, 0.0)
            self._blob(image, float(u), float(v), LED_PEAK)
        return self._finish(image)

    def _window(self, u: float, v: float, reach: float) -> tuple[slice, slice] | None:
        cam = self.camera
        u0, u1 = max(0, int(u - reach)), min(cam.width_px, int(u + reach) + 2)
        v0, v1 = max(0, int(v - reach)), min(cam.height_px, int(v + reach) + 2)
        if u0 >= u1 or v0 >= v1:
            return None  # out of view
        return slice(v0, v1), slice(u0, u1)

    def _disc(self, image: np.ndarray, u: float, v: float, radius: float, level: float) -> None:
        window = self._window(u, v, radius)
        if window is None:
            return
        # the edge antialiased: a pixel's share of the disc, a ramp one pixel wide
        d = np.sqrt((self.u[window] - u) ** 2 + (self.v[window] - v) ** 2)
        cover = np.clip(radius + 0.5 - d, 0.0, 1.0)
        image[window] += cover * (level - image[window])

    def _blob(self, image: np.ndarray, u: float, v: float, peak: float) -> None:
        window = self._window(u, v, 4 * LED_SIGMA)
        if window is None:
            return
        d2 = (self.u[window] - u) ** 2 + (self.v[window] - v) ** 2
        image[window] += peak * np.exp(-d2 / (2 * LED_SIGMA**2)).astype(np.float32)
