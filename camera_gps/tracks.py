"""The camera's tracks of the robots: bound by identity, kept by optimal association, and
taken up again by a camera started mid-mission. Pure: poses in, tracks out."""

from __future__ import annotations

import math

from base.epuck import V_MAX
from camera_gps.detect import Pose2, associate


class Tracker:
    """Robots' tracks: bound by identity at start-up, then kept by optimal association."""

    CONFIRM = 3  # frames a newly lit triplet must hold still before it is bound

    def __init__(self, period: float) -> None:
        self.tracks: dict[str, Pose2] = {}
        self.unseen: dict[str, float] = {}  # wall seconds since last seen
        self.period = period
        self._before: list[Pose2] = []  # triplets lit before the current robot was asked
        self._candidate: list[Pose2] = []  # the new triplet, frame after frame

    def _new(self, found: list[Pose2]) -> list[Pose2]:
        taken = [*self.tracks.values(), *self._before]
        return [p for p in found if all(math.dist(p[:2], t[:2]) > 0.05 for t in taken)]

    def start_binding(self, found: list[Pose2]) -> None:
        """What is lit before a robot is asked to light up is not that robot."""
        self._before = self._new(found)
        self._candidate = []

    def bind(self, robot: str, found: list[Pose2]) -> bool:
        """Bind `robot` to the one triplet that appeared since it was asked to light up and
        has stayed put for `CONFIRM` frames; True once bound."""
        new = self._new(found)
        if len(new) != 1:
            self._candidate = []  # none yet, or more than one new light: wait for a clear view
            return False
        if self._candidate and math.dist(self._candidate[-1][:2], new[0][:2]) > 0.01:
            self._candidate = []
        self._candidate.append(new[0])
        if len(self._candidate) < self.CONFIRM:
            return False
        self.tracks[robot] = new[0]
        self.unseen[robot] = 0.0
        self._before, self._candidate = [], []
        return True

    def update(self, found: list[Pose2], speed: float, dt: float | None = None) -> dict[str, bool]:
        """Move the tracks to this frame's triplets (`dt` wall seconds after the last);
        robot → seen. Each track's gate is how far its robot can have gone since it was last
        seen, at the e-puck's top speed: one lost track never widens another's."""
        dt = self.period if dt is None else dt
        robots = list(self.tracks)
        seen = dict.fromkeys(robots, False)
        gates = [0.02 + V_MAX * (self.unseen[r] + dt) * speed for r in robots]
        pairs = associate([self.tracks[r] for r in robots], found, gates)
        for index, match in pairs.items():
            robot = robots[index]
            self.tracks[robot] = found[match]
            seen[robot] = True
        for robot, ok in seen.items():
            self.unseen[robot] = 0.0 if ok else self.unseen[robot] + dt
        return seen

    def resume(self, saved: dict[str, Pose2], found: list[Pose2], gate: float) -> list[str]:
        """Take up the tracks a camera left (`saved`: each robot's last pose) in this frame's
        triplets: a robot whose triplet is within `gate` of where it was is placed again (it
        held still while no pose came); the robots placed, in `saved`'s order."""
        robots = list(saved)
        pairs = associate([saved[r] for r in robots], found, [gate] * len(robots))
        placed = []
        for index, match in sorted(pairs.items()):
            robot = robots[index]
            self.tracks[robot] = found[match]
            self.unseen[robot] = 0.0
            placed.append(robot)
        return placed
