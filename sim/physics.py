"""The floor's physics: e-pucks as unicycles on the true map, moved by their wheels' steps.

Pure functions and one small class, no I/O. A robot is a disc of the e-puck's 70 mm body; its
wheels (41 mm across, 53 mm apart, 1000 steps a turn) move it along an arc for each pair of
whole steps (the stepper motors' quantisation). A move that would put the disc into an
obstacle cell, off the floor or into another robot is refused: the robot stops there, its
body still turning as its wheels skid (else a robot nosed against a wall could never turn away),
and the collision is counted. Wheel slip (a share of every step lost) and speed noise are optional.
Coordinates follow SPEC §2: x along the rows, y along the columns, metres, θ from the x axis.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

import numpy as np

from base.epuck import RADIUS, STEP_LENGTH, WHEEL_BASE
from base.floor import CELL, distance_to_cell
from base.grid import FREE

MIN_GAP = 0.0005  # metres: closer than this, each piece of a move is checked


def arc(x: float, y: float, theta: float, left: float, right: float) -> tuple[float, float, float]:
    """The pose after the wheels roll `left` and `right` metres (an exact arc)."""
    ds = (left + right) / 2
    dtheta = (right - left) / WHEEL_BASE
    if abs(dtheta) < 1e-9:
        return x + ds * math.cos(theta), y + ds * math.sin(theta), theta
    radius = ds / dtheta
    x += radius * (math.sin(theta + dtheta) - math.sin(theta))
    y -= radius * (math.cos(theta + dtheta) - math.cos(theta))
    return x, y, _wrap(theta + dtheta)


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


@dataclass
class Body:
    x: float
    y: float
    theta: float
    trapped: bool = False  # the paper's trap: the wheels turn, the robot stays
    touching: bool = False  # in contact with something since its last free move


class Floor:
    """The true map and the robots' bodies on it."""

    def __init__(
        self,
        truth: np.ndarray,
        bodies: dict[str, Body],
        *,
        slip: float = 0.0,
        speed_noise: float = 0.0,
        seed: int = 0,
    ) -> None:
        self.truth = truth
        self.bodies = bodies
        self.slip = slip
        self.speed_noise = speed_noise
        self.random = random.Random(seed)
        self.collisions: dict[str, int] = dict.fromkeys(bodies, 0)
        self.size = truth.shape[0] * CELL, truth.shape[1] * CELL

    def clearance(self, robot: str, x: float, y: float) -> float:
        """Metres between the disc at (x, y) and the nearest wall, obstacle or other robot."""
        gap = min(x - RADIUS, self.size[0] - x - RADIUS, y - RADIUS, self.size[1] - y - RADIUS)
        reach = RADIUS + CELL
        for r in range(math.floor((x - reach) / CELL), math.floor((x + reach) / CELL) + 1):
            for c in range(math.floor((y - reach) / CELL), math.floor((y + reach) / CELL) + 1):
                if not (0 <= r < self.truth.shape[0] and 0 <= c < self.truth.shape[1]):
                    continue
                if self.truth[r, c] == FREE:
                    continue
                gap = min(gap, distance_to_cell(x, y, r, c) - RADIUS)
        for other, body in self.bodies.items():
            if other != robot:
                gap = min(gap, math.hypot(body.x - x, body.y - y) - 2 * RADIUS)
        return min(gap, CELL)  # obstacles were searched only this far

    def roll(self, robot: str, left_steps: int, right_steps: int) -> bool:
        """Move `robot` by its wheels' whole steps; False when a collision stopped it."""
        body = self.bodies[robot]
        if body.trapped or (left_steps == 0 and right_steps == 0):
            return True
        grip = 1.0 - self.slip
        left, right = left_steps * STEP_LENGTH * grip, right_steps * STEP_LENGTH * grip
        if self.speed_noise:
            left *= 1.0 + self.random.gauss(0.0, self.speed_noise)
            right *= 1.0 + self.random.gauss(0.0, self.speed_noise)
        # sphere tracing: each piece moves no further than the clearance, so it cannot hit
        # anything; only within MIN_GAP of contact is a piece tried and checked
        total = max(abs(left), abs(right))
        if total == 0.0:  # every step slipped
            return True
        remaining = 1.0
        while remaining > 1e-9:
            gap = self.clearance(robot, body.x, body.y)
            share = min(remaining, max(gap, MIN_GAP) / total)
            x, y, theta = arc(body.x, body.y, body.theta, left * share, right * share)
            if gap < MIN_GAP:
                after = self.clearance(robot, x, y)
                if after < 0 and after < gap:  # into something: it stops there, but turns
                    if not body.touching:
                        self.collisions[robot] += 1
                    body.touching = True
                    # the wheels skid against the obstacle and the body pivots: a disc's
                    # footprint does not change as it turns, so the rest of the turn is safe
                    dtheta = (right - left) * remaining / WHEEL_BASE
                    body.theta = _wrap(body.theta + dtheta)
                    return False
            body.x, body.y, body.theta = x, y, theta
            remaining -= share
        body.touching = False
        return True
