"""The simulated world process: the ground truth, grid-level motion, a perfect camera.

    python -m sim.world --config run.json --listen tcp/127.0.0.1:PORT

It holds the true map and every robot's true cell. An agent's `Goto` moves its robot from cell
centre to cell centre, arriving one step time T later (in wall time, T / speed); a move into an
obstacle, out of the map or onto another robot leaves the robot where it is. Every Tc it
publishes each robot's pose as a camera would, and it answers `world/map` queries with the
true map, which the agents' simulated radar reads. Physics and the camera replace this later
behind the same messages.
"""

from __future__ import annotations

import argparse
import logging
import math
import signal
import sys
import threading
import time

import zenoh

from seeingeye.bus import Bus, watch_end
from seeingeye.grid import FREE, Cell, inside
from seeingeye.launchfile import LaunchConfig
from seeingeye.mapfile import format_map
from seeingeye.messages import Goto, Pose, WorldMap, encode

CELL = 0.10  # metres

log = logging.getLogger("world")


def centre(cell: Cell) -> tuple[float, float]:
    """Cell ⟨k, j⟩'s centre: x along rows, y along columns (SPEC §2)."""
    return (cell[0] + 0.5) * CELL, (cell[1] + 0.5) * CELL


class World:
    """Robots on the true map; thread-safe, since Zenoh calls `goto` from its own thread."""

    def __init__(self, config: LaunchConfig) -> None:
        self.truth = config.truth()
        self.cells: dict[str, Cell] = {r.id: r.start for r in config.robots}
        self.heading: dict[str, float] = dict.fromkeys(self.cells, 0.0)
        self.arrivals: dict[str, tuple[float, Cell]] = {}
        self.travel = config.wall_step
        self.traps = {f.trap: f.at_step for f in config.faults if f.trap}
        self.lock = threading.Lock()

    def goto(self, message: Goto, now: float) -> None:
        with self.lock:
            if message.robot not in self.cells:
                log.warning("goto for unknown robot %s dropped", message.robot)
                return
            if message.step >= self.traps.get(message.robot, message.step + 1):
                return  # trapped: the robot's wheels turn, it goes nowhere
            self.arrivals[message.robot] = (now + self.travel, message.cell)

    def advance(self, now: float) -> None:
        """Finish the moves that are due; a blocked move leaves the robot where it was."""
        with self.lock:
            for robot, (due, cell) in list(self.arrivals.items()):
                if due > now:
                    continue
                del self.arrivals[robot]
                here = self.cells[robot]
                taken = any(c == cell for r, c in self.cells.items() if r != robot)
                step = abs(cell[0] - here[0]) + abs(cell[1] - here[1])
                if step > 1 or taken or not inside(self.truth.shape, cell):
                    continue
                if self.truth[cell] != FREE:
                    continue
                if cell != here:
                    self.heading[robot] = math.atan2(cell[1] - here[1], cell[0] - here[0])
                self.cells[robot] = cell

    def poses(self, stamp: float) -> list[Pose]:
        with self.lock:
            return [
                Pose(robot, *centre(cell), self.heading[robot], stamp)
                for robot, cell in self.cells.items()
            ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sim.world")
    parser.add_argument("--config", required=True)
    parser.add_argument("--namespace", required=True)
    parser.add_argument("--listen", required=True)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    config = LaunchConfig.read_json(args.config)
    world = World(config)
    period = config.wall_period  # the camera's Tc
    rows = format_map(world.truth)
    with Bus(args.namespace, listen=args.listen) as bus:
        logging.getLogger().addHandler(bus.log_handler("world"))
        bus.subscribe("robot/*/goto", Goto, lambda _k, m: world.goto(m, time.monotonic()))

        def serve(query: zenoh.Query) -> None:
            query.reply(bus.key("world/map"), encode(WorldMap(rows)))

        bus.serve("world/map", serve)
        bus.token("world")
        log.info("serving %s × %s cells, %d robots", *world.truth.shape, len(world.cells))
        ended = threading.Event()
        watch_end(bus, ended)
        while not ended.is_set():
            now = time.monotonic()
            world.advance(now)
            for pose in world.poses(time.time()):  # wall-clock stamps compare across processes
                bus.publish(f"robot/{pose.robot}/pose", pose, block=False)
            time.sleep(period)


if __name__ == "__main__":
    raise SystemExit(main())
