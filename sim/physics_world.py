"""The simulated floor with physics: virtual e-pucks behind pseudo-terminals, unicycle motion, a
camera that sees the true poses (with optional noise).

One thread does it all, in wall-clock ticks: it rolls every robot on by the wheel steps its
firmware made since the last tick (world time runs `speed` times faster than the wall), then
answers what the agents wrote on their serial links (so new speeds apply from now on), and every
Tc it publishes each robot's camera pose (`robot/<id>/pose`) and, when the camera is noisy, its
true pose (`robot/<id>/truth`). Nothing here knows about steps or cells except the trap faults,
which it learns from the coordinator's commands. A robot whose agent died keeps its last wheel
speeds and drives on until it touches something, as a real e-puck would; one that drives while
nothing comes over its link for `UNATTENDED` wall seconds (a driving agent writes its speeds
every Tc) is said on `robot/<id>/unattended`, every second while it lasts, for the launcher
to stop it.
"""

from __future__ import annotations

import math
import random
import select
import threading
import time
from pathlib import Path

from base.bus import Bus
from base.epuck import RADIUS
from base.floor import centre
from base.launchfile import LaunchConfig
from base.logs import logger
from base.messages import Command, Pose, Unattended
from sim.physics import Body, Floor
from sim.ptys import EpuckPort
from sim.radio import PERFECT, LinkFaults, Radio

log = logger("world")
MAX_ROLL = 0.05  # world seconds: a longer gap between ticks is rolled in pieces
TICK = 0.002  # wall seconds between ticks when no link has anything to say
TOUCH_QUIET = 5.0  # wall seconds after a logged contact in which further ones are not logged
#: wall seconds a robot may drive with its link silent before it is said unattended (at
#: least, and at least ten of the controller's samples)
UNATTENDED = 0.5
LINGER = 1.0  # wall seconds the links stay up after the mission's end
RESAY = 1.0  # wall seconds between two reports of the same unattended robot


def run_physics(bus: Bus, config: LaunchConfig, links: Path, ended: threading.Event) -> None:
    """The physics world's work (`world = "physics"`): the virtual e-pucks' links at
    `links/<id>.tty`, their motion and poses until the mission ends, then the links a while
    longer for the agents' last stops."""
    physics = PhysicsWorld(config, links)
    try:
        bus.subscribe("robot/*/cmd", Command, lambda _k, m: physics.on_command(m))
        bus.token("world")
        log.info(
            "physics on %s × %s cells: %s",
            *physics.floor.truth.shape,
            ", ".join(f"{r} on {p.device}" for r, p in physics.ports.items()) or "no robot",
        )
        physics.run(bus, ended)
        physics.linger(LINGER + config.wall_step)  # the agents wake within a step
    finally:
        physics.close()


class PhysicsWorld:
    def __init__(self, config: LaunchConfig, links: Path, seed: int = 0) -> None:
        self.config = config
        simulated = [r for r in config.robots if not r.port]
        for robot in config.robots:
            if robot.port:
                log.info(
                    "%s is a real e-puck on %s: its poses must come from a camera",
                    robot.id,
                    robot.port,
                )
        bodies = {r.id: Body(*centre(r.start), 0.0) for r in simulated}
        self.floor = Floor(
            config.truth(), bodies, slip=config.slip, speed_noise=config.speed_noise, seed=seed
        )
        self.cuts = {f.cut: f for f in config.faults if f.cut and f.cut in bodies}
        faults = LinkFaults(**config.link) if config.link else PERFECT
        self.ports = {
            r.id: EpuckPort(
                links / f"{r.id}.tty",
                radio=Radio(faults, config.speed, seed * 1000 + i)
                if config.link or r.id in self.cuts
                else None,
            )
            for i, r in enumerate(simulated)
        }
        self.traps = {f.trap: f.at_step for f in config.faults if f.trap and f.trap in bodies}
        self.random = random.Random(seed)
        self.noise = config.pose_noise
        self.speed = config.speed
        self.rendered = config.camera != "perfect"  # camera_gps sees the robots (renders the truth)
        self.quiet: dict[str, float] = {}  # robot → when its next contact is logged
        self.unattended_after = max(UNATTENDED, 10 * config.wall_period)
        self.adrift: dict[str, float] = {}  # unattended robot → when it is said next
        self.out: dict[str, bool] = {}  # robot → its link is out

    def on_command(self, command: Command) -> None:
        cut = self.cuts.get(command.robot)
        if cut is not None and command.step >= cut.at_step:
            del self.cuts[command.robot]  # once: halfway through the step, the robots moving
            radio = self.ports[command.robot].radio
            assert radio is not None
            radio.cut(time.monotonic() + self.config.wall_step / 2, cut.seconds)
            log.info(
                "step %d: %s's link is cut for %.1f s", command.step, command.robot, cut.seconds
            )
        at = self.traps.get(command.robot)
        if at is not None and command.step >= at and not self.floor.bodies[command.robot].trapped:
            self.floor.bodies[command.robot].trapped = True  # a bool: safe across threads
            log.info("step %d: %s is trapped", command.step, command.robot)

    def _outages(self, now: float) -> None:
        """Say when a robot's link goes out and comes back."""
        for robot, port in self.ports.items():
            if port.radio is None:
                continue
            down = port.radio.down(now)
            if down != self.out.get(robot, False):
                self.out[robot] = down
                if down:
                    log.warning("%s's link is out: the robot keeps its last wheel speeds", robot)
                else:
                    log.warning("%s's link is back", robot)

    def roll(self, world_seconds: float) -> None:
        """Every robot on by what its wheels did in `world_seconds`."""
        while world_seconds > 1e-12:
            dt = min(world_seconds, MAX_ROLL)
            world_seconds -= dt
            for robot, port in self.ports.items():
                left, right = port.epuck.advance(dt)
                before = self.floor.collisions[robot]
                if (
                    not self.floor.roll(robot, left, right)
                    and self.floor.collisions[robot] > before
                ):
                    self._touched(robot)

    def _touched(self, robot: str) -> None:
        """Log a contact, at most once every TOUCH_QUIET wall seconds per robot: a robot
        rocking against a wall touches it anew at every sample."""
        now = time.monotonic()
        if now < self.quiet.get(robot, 0.0):
            return
        self.quiet[robot] = now + TOUCH_QUIET
        body = self.floor.bodies[robot]
        log.warning(
            "%s touched something at (%.3f, %.3f) m (%d contacts so far)",
            robot,
            body.x,
            body.y,
            self.floor.collisions[robot],
        )

    def unattended(self, now: float) -> list[Unattended]:
        """The robots driving with nobody at their link, each due to be said again."""
        out = []
        for robot, port in self.ports.items():
            left, right = port.epuck.left, port.epuck.right
            quiet = now - port.heard
            if not (left or right) or quiet < self.unattended_after:
                if self.adrift.pop(robot, None) is not None:
                    log.info("%s: stopped or driven again after being unattended", robot)
                continue
            if now < self.adrift.get(robot, now):
                continue
            if robot not in self.adrift:
                log.warning(
                    "%s drives at (%d, %d) steps/s with nothing on its link for %.2f s",
                    robot,
                    left,
                    right,
                    quiet,
                )
            self.adrift[robot] = now + RESAY
            out.append(Unattended(robot, left, right, round(quiet, 3), time.time()))
        return out

    def poses(self, stamp: float) -> list[tuple[Pose, Pose]]:
        """(camera, truth) for every simulated robot."""
        out = []
        jitter = self.noise / RADIUS  # the heading comes from LEDs about a body radius apart
        for robot, b in self.floor.bodies.items():
            truth = Pose(robot, b.x, b.y, b.theta, stamp, leds=self.ports[robot].epuck.leds)
            seen = truth
            if self.noise:
                seen = Pose(
                    robot,
                    b.x + self.random.uniform(-self.noise, self.noise),
                    b.y + self.random.uniform(-self.noise, self.noise),
                    math.remainder(b.theta + self.random.uniform(-jitter, jitter), math.tau),
                    stamp,
                )
            out.append((seen, truth))
        return out

    def run(self, bus: Bus, ended: threading.Event) -> None:
        period = self.config.wall_period
        last = time.monotonic()
        next_pose = last
        ports = list(self.ports.values())
        while not ended.is_set():
            wait = max(0.0, min(TICK, next_pose - time.monotonic()))
            ready, _, _ = select.select(ports, [], [], wait)
            now = time.monotonic()
            self.roll((now - last) * self.speed)
            last = now
            for port in ready:
                port.pump()
            for port in ports:  # the radio's bytes that are due, both ways
                port.tick(now)
            self._outages(now)
            if now >= next_pose:
                next_pose = max(next_pose + period, now)
                for seen, truth in self.poses(time.time()):
                    if not self.rendered:  # the world is the (perfect or noisy) camera
                        bus.publish(f"robot/{seen.robot}/pose", seen, block=False)
                    if self.noise or self.rendered:  # else the camera's pose is the truth
                        bus.publish(f"robot/{seen.robot}/truth", truth, block=False)
                for report in self.unattended(now):
                    bus.publish(f"robot/{report.robot}/unattended", report, block=False)

    def linger(self, seconds: float) -> None:
        """Keep answering the links for a while after the mission's end: the agents stop their
        robots on their way out, and a stop nobody answers is a robot left driving."""
        end = time.monotonic() + seconds
        ports = list(self.ports.values())
        while (left := end - time.monotonic()) > 0:
            ready, _, _ = select.select(ports, [], [], min(left, TICK))
            for port in ready:
                port.pump()
            for port in ports:
                port.tick(time.monotonic())

    def close(self) -> None:
        radios = [(r, p.radio) for r, p in self.ports.items() if p.radio is not None]
        if radios:
            log.info(
                "the links: %s",
                ", ".join(
                    f"{r} {x.lost} bytes lost, {x.garbled} garbled, {x.blocked} cut off"
                    for r, x in radios
                ),
            )
        driving = [
            f"{r} at ({p.epuck.left}, {p.epuck.right}) steps/s"
            for r, p in self.ports.items()
            if p.epuck.left or p.epuck.right
        ]
        if driving:
            log.warning("at the end, still driving: %s", ", ".join(driving))
        else:
            log.info("at the end, every robot stopped")
        for port in self.ports.values():
            port.close()
