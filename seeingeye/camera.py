"""The ceiling camera's geometry (SPEC §7), shared by the rendered camera and the detector.

A pinhole camera at height H above the centre of the floor, looking straight down, with square
pixels: the image's u axis runs along the floor's y (the map's columns), v along x (its rows),
and the focal length is chosen so the floor fits the frame with a small margin. A point at
height z is seen at u = cu + f (y − y0) / (H − z), v = cv + f (x − x0) / (H − z): the e-puck's
LEDs, h above the floor, appear pushed outward from the point under the camera, and the paper's
correction r′ = r (H − h) / H undoes it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

WIDTH, HEIGHT = 1280, 960  # pixels, the AVT Marlin F-131B's frame
CAMERA_HEIGHT = 2.5  # metres above the floor
LED_HEIGHT = 0.04  # the LEDs above the floor (h)
LED_RING = 0.034  # the LED ring's radius (R)


@dataclass(frozen=True)
class Camera:
    floor: tuple[float, float]  # metres along x (rows) and y (columns)
    height: float = CAMERA_HEIGHT
    width_px: int = WIDTH
    height_px: int = HEIGHT

    margin: float = 0.04  # the frame sees this share beyond the floor: LEDs at the edge,
    # pushed outward by perspective, stay in view

    @property
    def f(self) -> float:
        """Pixels per metre at the floor, times H: the floor (and its margin) fits the frame."""
        span = 1.0 + self.margin
        return self.height * min(
            self.width_px / (span * self.floor[1]), self.height_px / (span * self.floor[0])
        )

    @property
    def centre(self) -> tuple[float, float]:
        return self.floor[0] / 2, self.floor[1] / 2

    def project(self, x: np.ndarray, y: np.ndarray, z: float | np.ndarray = 0.0):
        """Floor metres (at height z) → pixel (u, v)."""
        scale = self.f / (self.height - np.asarray(z))
        x0, y0 = self.centre
        return (
            self.width_px / 2 + scale * (np.asarray(y) - y0),
            self.height_px / 2 + scale * (np.asarray(x) - x0),
        )

    def floor_point(self, u: np.ndarray, v: np.ndarray):
        """Pixel (u, v) → the floor point (z = 0) seen there."""
        x0, y0 = self.centre
        scale = self.height / self.f
        return (
            x0 + (np.asarray(v) - self.height_px / 2) * scale,
            y0 + (np.asarray(u) - self.width_px / 2) * scale,
        )

    def lifted(self, x: np.ndarray, y: np.ndarray, h: float):
        """The paper's perspective correction: a point h above the floor, seen at floor point
        (x, y), is really at r′ = r (H − h) / H from the point under the camera."""
        x0, y0 = self.centre
        k = (self.height - h) / self.height
        return x0 + (np.asarray(x) - x0) * k, y0 + (np.asarray(y) - y0) * k


def led_spacing(ring: float = LED_RING) -> tuple[float, float]:
    """The front LEDs' distances: A to B (= A to C, 45° apart) and B to C (90° apart)."""
    return 2 * ring * math.sin(math.pi / 8), ring * math.sqrt(2)
