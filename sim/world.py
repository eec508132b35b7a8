"""The simulated world process: the ground truth, the robots' motion, a perfect camera.

    python -m sim.world --config run.json --namespace NS --listen tcp/127.0.0.1:PORT [--links DIR]

It holds the true map and answers `world/map` queries with it (the agents' simulated radar
reads it). With `world = "physics"` (`sim.physics_world`) every simulated robot is a virtual
e-puck behind a pseudo-terminal linked at `DIR/<id>.tty`, driven by its agent's wheel speeds.
With `world = "grid"` (`GridWorld` below) an agent's `Goto` moves its robot from cell centre
to cell centre, arriving one step time T later (in wall time, T / speed); a move into an
obstacle, out of the map or onto a robot that stays leaves the robot where it is, and from
then on the robot's poses carry that step (`Pose.moved`): the agent reports when the world is done,
however late a busy machine makes that. With physics, every Tc it publishes each robot's pose as
a camera would; on the grid, where a robot only moves once a step, a robot's pose goes out as
soon as it changes, and otherwise every `HEARTBEAT` (a pose every Tc of a robot standing still
was 19 a step for each robot at speed 300, decoded by its agent and recorded, and nothing new).
"""

from __future__ import annotations

import argparse
import logging
import math
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import cast

import zenoh

from base import logs
from base.bus import Bus, bus_arguments, watch_end
from base.floor import centre
from base.grid import FREE, Cell, inside
from base.launchfile import LaunchConfig
from base.logs import logger
from base.mapfile import format_map
from base.messages import Goto, Pose, WorldMap, encode
from base.plugins import load
from base.stopping import leave_on
from base.world_kinds import world_kind

log = logger("world")
WorldRun = Callable[[Bus, LaunchConfig, Path, threading.Event], None]
HOLD = 1.0  # wall seconds a move onto a robot waits, at most, for that robot's own move


class GridWorld:
    """Robots on the true map; thread-safe, since Zenoh calls `goto` from its own thread."""

    def __init__(self, config: LaunchConfig) -> None:
        self.truth = config.truth()
        self.cells: dict[str, Cell] = {r.id: r.start for r in config.robots}
        self.heading: dict[str, float] = dict.fromkeys(self.cells, 0.0)
        self.arrivals: dict[str, tuple[float, Cell, int]] = {}
        self.done: dict[str, int] = dict.fromkeys(self.cells, -1)  # each robot's last Goto's step
        self.travel = config.wall_step
        # at most half the agents' wait for the world's answer: a move held longer would be
        # reported as not made, and then made
        self.hold = min(HOLD, config.report_timeout / 2) + self.travel
        self.traps = {f.trap: f.at_step for f in config.faults if f.trap}
        self.lock = threading.Lock()

    def goto(self, message: Goto, now: float) -> None:
        with self.lock:
            if message.robot not in self.cells:
                log.warning("goto for unknown robot %s dropped", message.robot)
                return
            self.arrivals[message.robot] = (now + self.travel, message.cell, message.step)

    def advance(self, now: float) -> None:
        """Finish the moves that are due; a blocked move leaves the robot where it was. Either
        way the robot's poses say from now on that its move of that step is over (`moved`).

        A step's moves happen together, as the planner means them: a robot may follow another
        into the cell it leaves in the same step. So a due move onto a robot that has not yet
        carried out its own move of that step waits for it (at most `HOLD` wall seconds, or
        half the agents' `report_timeout` if less, for a robot that never gets one: lost, or
        killed), and is then decided; moves that wait on each other in a ring (a swap) are
        refused together."""
        with self.lock:
            while self._finish_one(now):
                pass

    def _finish_one(self, now: float) -> bool:
        """Carry out (or refuse) the first due move that need not wait; False if there is none."""
        held: dict[str, str] = {}  # a due move -> the robot in its way, still to move
        for robot, (due, cell, step) in self.arrivals.items():
            if due > now:
                continue
            holder = next((r for r, c in self.cells.items() if c == cell and r != robot), None)
            if holder is not None and self.done[holder] < step and now < due + self.hold:
                held[robot] = holder
                continue
            self._finish(robot, blocked=holder is not None)
            return True
        for robot in held:  # a ring of due moves, each waiting on the next: none can go
            seen, r = {robot}, held[robot]
            while r in held and r not in seen:
                seen.add(r)
                r = held[r]
            if r == robot:
                for r in seen:
                    self._finish(r, blocked=True)
                return True
        return False

    def _finish(self, robot: str, blocked: bool) -> None:
        _, cell, step = self.arrivals.pop(robot)
        self.done[robot] = step
        if blocked or step >= self.traps.get(robot, step + 1):
            return  # in the way, or trapped: the robot's wheels turn, it goes nowhere
        here = self.cells[robot]
        hop = abs(cell[0] - here[0]) + abs(cell[1] - here[1])
        if hop > 1 or not inside(self.truth.shape, cell) or self.truth[cell] != FREE:
            return
        if cell != here:
            self.heading[robot] = math.atan2(cell[1] - here[1], cell[0] - here[0])
        self.cells[robot] = cell

    def poses(self, stamp: float) -> list[Pose]:
        with self.lock:
            return [
                Pose(robot, *centre(cell), self.heading[robot], stamp, moved=self.done[robot])
                for robot, cell in self.cells.items()
            ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sim.world")
    bus_arguments(parser, world=True)
    parser.add_argument("--links", type=Path, help="folder for the virtual e-pucks' ports")
    logs.add_argument(parser)
    args = parser.parse_args(argv)
    logs.setup("world", args.log_level)
    leave_on(lambda: SystemExit(0))
    config = LaunchConfig.read_json(args.config)
    run = load_world(config.world)
    with Bus.of_process(args, "world") as bus:
        logging.getLogger().addHandler(bus.log_handler("world"))
        rows = format_map(config.truth())

        def serve(query: zenoh.Query) -> None:
            query.reply(bus.key("world/map"), encode(WorldMap(rows)))

        if config.camera == "perfect":  # else the camera's obstacle grid is the map
            bus.serve("world/map", serve)
        ended = threading.Event()
        watch_end(bus, ended)
        run(bus, config, args.links or Path(args.config).parent, ended)
    return 0


def load_world(name: str) -> WorldRun:
    """The function that runs a world of kind `name` (`base.world_kinds`)."""
    kind = world_kind(name)
    return cast(WorldRun, load(kind.runs, f"world {name!r}"))


def run_grid(bus: Bus, config: LaunchConfig, _links: Path, ended: threading.Event) -> None:
    """The grid world's work (`world = "grid"`): cell hops until the mission ends."""
    grid_loop(bus, GridWorld(config), config.wall_period, ended)


#: Wall seconds between poses of a grid robot whose pose has not changed.
HEARTBEAT = 0.1


def grid_loop(bus: Bus, world: GridWorld, period: float, ended: threading.Event) -> None:
    bus.subscribe("robot/*/goto", Goto, lambda _k, m: world.goto(m, time.monotonic()))
    bus.token("world")
    log.info("grid motion on %s × %s cells, %d robots", *world.truth.shape, len(world.cells))
    said: dict[str, tuple[tuple[float, float, float, int], float]] = {}  # what, and when
    while not ended.is_set():
        now = time.monotonic()
        world.advance(now)
        for pose in world.poses(time.time()):  # wall-clock stamps compare across processes
            what = (pose.x, pose.y, pose.theta, pose.moved)
            last = said.get(pose.robot)
            if last is None or last[0] != what or now - last[1] >= HEARTBEAT:
                bus.publish(f"robot/{pose.robot}/pose", pose, block=False)
                said[pose.robot] = what, now
        time.sleep(period)


if __name__ == "__main__":
    raise SystemExit(main())
