"""One step of real motion: the DFL loop at Tc over the serial link, on the camera's poses.

The reference runs from the last measured position to the commanded cell's centre (through
its own cell's centre first when it starts off it: `OFF_CENTRE`), reached at T (world
seconds; the wall clock runs `speed` times slower). Each sample takes the newest pose,
carried forward over its age at the speeds last sent (`predict`); one older than
`stale_after` stops the robot until poses return. The robot is stopped
at the end of every step; the cell it then stands in, by its measured pose, is the one
reported. Link failures never escape: the sample is lost, counted and the loop goes on.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

from agents.dfl import Dfl, Gains, Reference, wheel_speeds
from agents.link import EpuckLink, LinkError
from base.floor import cell_at, centre
from base.grid import Cell
from base.logs import logger
from base.messages import Drive, Pose

log = logger("drive")

#: a step that starts farther than this from its cell's centre (m) goes back to it first
OFF_CENTRE = 0.01


@dataclass
class Clock:
    """World time against the wall: T and Tc in world seconds, `speed` world s per wall s."""

    T: float
    Tc: float
    speed: float

    @property
    def samples(self) -> int:
        return max(1, round(self.T / self.Tc))

    def wall(self, world_seconds: float) -> float:
        return world_seconds / self.speed


def predict(
    pose: Pose, moving: tuple[float, float], now: float, clock: Clock, Tc: float
) -> tuple[float, float, float]:
    """The pose carried forward over its age (camera and bus lag) at the (v, ω) last sent:
    a pose a sample old lags a robot on its reference by v·Tc, 3 mm at the lab's pace.
    The age is bounded to [0, 2 Tc]: clocks of two hosts may disagree."""
    age = min(max(0.0, (now - pose.stamp) * clock.speed), 2 * Tc)
    v, omega = moving
    theta = pose.theta + omega * age / 2  # the mean heading over the interval
    return (
        pose.x + v * age * math.cos(theta),
        pose.y + v * age * math.sin(theta),
        pose.theta + omega * age,
    )


@dataclass
class Driver:
    link: EpuckLink
    clock: Clock
    latest: Callable[[], tuple[Pose | None, float]]  # newest pose, its arrival (monotonic)
    publish: Callable[[Drive], None] = lambda _d: None
    gains: Gains = field(default_factory=Gains)
    stale_after: float = 0.0  # world seconds; 0: five samples
    trouble: Counter[str] = field(default_factory=Counter)
    lateness: list[float] = field(default_factory=list)  # wall seconds, every sample
    adrift: bool = False  # the link failed and the last stop did not get through

    def _fresh(self) -> Pose | None:
        pose, arrived = self.latest()
        bound = self.clock.wall(self.stale_after or 5 * self.clock.Tc)
        if pose is None or time.monotonic() - arrived > bound:
            return None
        return pose

    def halt(self, within: float = 0.0) -> bool:
        """Stop the wheels, trying for up to `within` wall seconds (reconnecting if need be);
        False when the robot could not be told (it is then adrift: it may drive on)."""
        if self.link.halt(within):
            self.adrift = False
            return True
        self.trouble["stop failed"] += 1
        if not self.adrift:
            log.warning("could not stop the robot on %s: it may drive on, blind", self.link.port)
        self.adrift = True
        return False

    def step(self, step: int, cell: Cell, robot: str) -> Cell | None:
        """Drive to `cell` over one step; the cell the robot ends in (None: no pose)."""
        Tc, wall_Tc = self.clock.Tc, self.clock.wall(self.clock.Tc)
        start = self._fresh()
        waited = time.monotonic() + self.clock.wall(self.clock.T / 4)
        while start is None and time.monotonic() < waited:  # a late pose costs a little time
            time.sleep(wall_Tc / 4)
            start = self._fresh()
        if start is None:
            self.trouble["no pose at start"] += 1
            self.halt()
            time.sleep(self.clock.wall(self.clock.T))
            pose, _ = self.latest()
            return None if pose is None else cell_at(pose.x, pose.y)
        here = centre(cell_at(start.x, start.y))
        off = math.dist((start.x, start.y), here) > OFF_CENTRE and here != centre(cell)
        reference = Reference(
            (start.x, start.y), centre(cell), self.clock.T, Tc, via=here if off else None
        )
        control = Dfl(self.gains)
        moving = (0.0, 0.0)  # the (v, ω) last sent
        cut = False  # the link failed this step (and has not answered since)
        t0 = time.monotonic()
        for k in range(self.clock.samples):
            due = t0 + k * wall_Tc
            pause = due - time.monotonic()
            if pause > 0:
                time.sleep(pause)
            late = max(0.0, time.monotonic() - due)
            self.lateness.append(late)
            pose = self._fresh()
            left = right = 0
            v = omega = 0.0
            if pose is None:
                self.trouble["stale pose"] += 1
                self.halt()
                moving, control.xi = (0.0, 0.0), 0.0  # it is at rest now
            else:
                now_pose = predict(pose, moving, time.time(), self.clock, Tc)
                v, omega = control.update(now_pose, reference.p, reference.v, Tc)
                left, right = wheel_speeds(v, omega)
                moving = (v, omega)
                try:
                    # once the link has failed this step, one try a sample (not three):
                    # the robot drives on at its last speeds until one gets through
                    self.link.speed(left, right, tries=1 if cut else None)
                    if cut:
                        log.info("step %d: the link is back", step)
                    cut = False
                except LinkError as err:
                    moving = (0.0, 0.0)  # the robot never got these speeds
                    self.trouble["link"] += 1
                    if not cut:
                        log.warning("step %d: the link failed (%s)", step, err)
                    cut = True
            x_ref, y_ref = reference.p
            self.publish(
                Drive(
                    robot,
                    step,
                    k,
                    x_ref,
                    y_ref,
                    v,
                    omega,
                    left,
                    right,
                    late,
                    pose is None,
                    time.time(),
                )
            )
            reference.advance()
        end = t0 + self.clock.samples * wall_Tc
        time.sleep(max(0.0, end - time.monotonic()))
        self.halt(within=self.clock.wall(self.clock.T) / 2)
        stopped = time.monotonic()
        # the pose the report uses is one taken after the stop
        for _ in range(20):
            pose, arrived = self.latest()
            if pose is not None and arrived > stopped:
                break
            time.sleep(wall_Tc / 2)
        pose, _ = self.latest()
        return None if pose is None else cell_at(pose.x, pose.y)
