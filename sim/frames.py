"""The simulation's camera as a frame source (`--frames sim.frames:rendered`).

Frames are rendered (`sim.camera`) from the world's true poses and LED states
(`robot/<id>/truth`). A `blind` fault makes the source deliver nothing for a few steps, as an
unplugged camera would.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from base.bus import Bus
from base.camera import Camera
from base.launchfile import LaunchConfig
from base.messages import Mission, Pose
from sim.camera import Renderer, Seen


class Rendered:
    """Frames of the true poses, and the truth itself for the camera's identity check."""

    def __init__(self, camera: Camera, truth: np.ndarray, seed: int = 0) -> None:
        self.renderer = Renderer(camera, truth, seed=seed)
        self.truths: dict[str, Pose] = {}
        self.lock = threading.Lock()
        self.blind: list[tuple[int, int]] = []  # (from step, to step) without frames
        self.step = 0

    def on_mission(self, _key: str, mission: Mission) -> None:
        self.step = mission.step + 1  # the step being carried out

    def on_truth(self, _key: str, pose: Pose) -> None:
        with self.lock:
            self.truths[pose.robot] = pose

    def empty(self) -> np.ndarray:
        return self.renderer.empty()

    def nearest(self, x: float, y: float) -> str | None:
        with self.lock:
            if not self.truths:
                return None
            return min(self.truths.values(), key=lambda p: math.dist((p.x, p.y), (x, y))).robot

    def frame(self) -> np.ndarray | None:
        if any(start <= self.step < end for start, end in self.blind):
            return None
        with self.lock:
            seen = [
                Seen(p.x, p.y, p.theta, (bool(p.leds & 1), bool(p.leds & 2), bool(p.leds & 128)))
                for p in self.truths.values()
            ]
        return self.renderer.frame(seen)


def rendered(config: LaunchConfig, camera: Camera, bus: Bus) -> Rendered:
    """The rendered camera of `config`'s world, fed by the world's truth on `bus`."""
    source = Rendered(camera, config.truth())
    bus.subscribe("robot/*/truth", Pose, source.on_truth)
    bus.subscribe("mission", Mission, source.on_mission)
    source.blind = [(f.at_step, f.at_step + f.blind) for f in config.faults if f.blind]
    return source
