"""The robot's inner loop (SPEC §6): a straight reference to the next cell, tracked by dynamic
feedback linearisation of the unicycle, turned into e-puck wheel speeds. Pure, no I/O.

Every Tc the reference advances, P_r(k+1) = P_r(k) + V_r(k) Tc, and re-aims at the cell's
centre, V_r(k+1) = (P_fin − P_r(k+1)) / (T − (k+1) Tc): a straight segment from the last
measured position, reached at T. The controller keeps ξ = v as its extra state:
u = a_r + Kp (p_r − p) + Kd (v_r − ṗ), ṗ = ξ (cos θ, sin θ), ξ̇ = u1 cos θ + u2 sin θ,
ω = (u2 cos θ − u1 sin θ) / ξ. Forward and reverse both work (ξ may be negative).

The paper holds ω = 0 while |ξ| is under its lower bound. A robot at rest whose next cell is
beside it (a 90° turn) would then never start: the projection of u on its heading is zero,
so ξ never grows. We divide by the bound instead (ω saturates: the robot turns on the spot
until the cell is ahead or behind), which is what the paper's robots were seen to do. While
|ξ| is under the bound the direction (forward or reverse) chosen at rest is kept: with the
cell square to the wheels' axis, pose noise flipped the sign of a near-zero ξ every sample
and the robot rocked on the spot for a whole step (seen in `bench motion`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from base.epuck import MAX_WHEEL, STEP_LENGTH, V_MAX, WHEEL_BASE


@dataclass(frozen=True)
class Gains:
    kp: float = 2.0  # 1/s²
    kd: float = 2.8  # 1/s: with kp, critically damped
    xi_min: float = 0.004  # m/s: |ξ| is never divided by less
    omega_max: float = 2.0  # rad/s: at Tc = 0.2 s, 23° a sample at most


class Reference:
    """The reference of one step, sampled every Tc (world seconds): straight to the goal, or
    through `via` first (a robot that starts off its cell's centre goes back to it: a
    diagonal from off the centre can take its body over an obstacle's corner)."""

    def __init__(
        self,
        start: tuple[float, float],
        goal: tuple[float, float],
        T: float,
        Tc: float,
        via: tuple[float, float] | None = None,
    ) -> None:
        self.p = start
        self.goal = goal
        self.T, self.Tc = T, Tc
        self.k = 0
        self.via, self.at_via = via, 0.0
        if via is not None:
            first = math.dist(start, via)
            share = first / (first + math.dist(via, goal)) if first else 0.0
            samples = round(T / Tc)
            self.at_via = Tc * min(max(1, round(share * samples)), samples - 1)
        self.v = self._towards(0.0)

    def _towards(self, t: float) -> tuple[float, float]:
        target, until = (self.via, self.at_via) if self.via is not None else (self.goal, self.T)
        left = until - t
        return ((target[0] - self.p[0]) / left, (target[1] - self.p[1]) / left)

    def advance(self) -> None:
        self.k += 1
        self.p = (self.p[0] + self.v[0] * self.Tc, self.p[1] + self.v[1] * self.Tc)
        t = self.k * self.Tc
        if self.via is not None and t >= self.at_via - 1e-9:
            self.p, self.via = self.via, None
        if self.T - t <= 1e-9:  # the step's time is up: hold the cell's centre
            self.p, self.v = self.goal, (0.0, 0.0)
        else:
            self.v = self._towards(t)


@dataclass
class Dfl:
    """The controller's state for one step; the robot is at rest when it starts (ξ = 0)."""

    gains: Gains = Gains()
    xi: float = 0.0
    direction: float = 0.0  # +1 forward, −1 reverse: kept while |ξ| is under its bound

    def update(
        self,
        pose: tuple[float, float, float],
        p_ref: tuple[float, float],
        v_ref: tuple[float, float],
        Tc: float,
    ) -> tuple[float, float]:
        """(v, ω) for the next Tc from the measured pose (x, y, θ) and the reference."""
        x, y, theta = pose
        g = self.gains
        c, s = math.cos(theta), math.sin(theta)
        u1 = g.kp * (p_ref[0] - x) + g.kd * (v_ref[0] - self.xi * c)
        u2 = g.kp * (p_ref[1] - y) + g.kd * (v_ref[1] - self.xi * s)
        along = u1 * c + u2 * s
        self.xi = max(-V_MAX, min(V_MAX, self.xi + along * Tc))
        if abs(self.xi) >= g.xi_min:
            self.direction = 1.0 if self.xi > 0 else -1.0
        elif not self.direction:  # chosen once from rest: noise must not flip it each sample
            self.direction = 1.0 if along >= 0 else -1.0
        omega = (u2 * c - u1 * s) / (self.direction * max(abs(self.xi), g.xi_min))
        omega = max(-g.omega_max, min(g.omega_max, omega))
        return self.xi, omega


def wheel_speeds(v: float, omega: float) -> tuple[int, int]:
    """(left, right) steps/s for (v, ω); both scaled down together past the firmware's clamp,
    so the turn's radius is kept."""
    left = (v - omega * WHEEL_BASE / 2) / STEP_LENGTH
    right = (v + omega * WHEEL_BASE / 2) / STEP_LENGTH
    top = max(abs(left), abs(right))
    if top > MAX_WHEEL:
        left, right = left * MAX_WHEEL / top, right * MAX_WHEEL / top
    return round(left), round(right)
