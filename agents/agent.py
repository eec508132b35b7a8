"""A robot's process: take the step's command, drive there, sense (observers), report.

    python -m agents --id obs2 --role observer --config run.json --namespace NS --connect EP

Motion is grid-level for now: the agent asks the world to drive its robot to the commanded
cell (`Goto`) and waits for the camera's poses to show it there, or for the step to run out;
the cell it reports is the one its last pose falls in. Observers read their SV from the
world's map (the simulated radar). A report is repeated until the next command comes, so a
coordinator that joined late, or a lost message, costs a little time and never a step.
"""

from __future__ import annotations

import argparse
import logging
import math
import queue
import signal
import sys
import threading
import time

from seeingeye.bus import Bus
from seeingeye.grid import Cell, sv_states
from seeingeye.launchfile import LaunchConfig
from seeingeye.mapfile import parse_map
from seeingeye.messages import Command, Goto, Mission, Pose, Report, WorldMap

CELL = 0.10
START_TIMEOUT = 30.0  # seconds to find the world and the first pose

log = logging.getLogger("agent")


def cell_of(pose: Pose) -> Cell:
    return math.floor(pose.x / CELL), math.floor(pose.y / CELL)


class Agent:
    """The robot's view of the bus: its latest pose, its commands, the mission's end."""

    def __init__(self, robot: str) -> None:
        self.robot = robot
        self.pose: Pose | None = None
        self.moved = threading.Condition()
        self.commands: queue.Queue[Command] = queue.Queue()
        self.over = threading.Event()

    def on_pose(self, _key: str, pose: Pose) -> None:
        if pose.robot == self.robot:
            with self.moved:
                self.pose = pose
                self.moved.notify_all()

    def on_command(self, _key: str, command: Command) -> None:
        if command.robot == self.robot:
            self.commands.put(command)

    def on_mission(self, _key: str, mission: Mission) -> None:
        if mission.status != "running":
            self.over.set()

    def wait_cell(self, cell: Cell | None, timeout: float) -> Cell | None:
        """Wait until the pose shows `cell` (any pose when None); return the pose's cell."""
        with self.moved:
            self.moved.wait_for(
                lambda: self.pose is not None and (cell is None or cell_of(self.pose) == cell),
                timeout,
            )
            return None if self.pose is None else cell_of(self.pose)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m agents")
    parser.add_argument("--id", required=True)
    parser.add_argument("--role", required=True, choices=("observer", "actor"))
    parser.add_argument("--config", required=True)
    parser.add_argument("--namespace", required=True)
    parser.add_argument("--connect", required=True)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format=f"{args.id}: %(message)s")
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    config = LaunchConfig.read_json(args.config)
    mine = [r for r in config.robots if r.id == args.id]
    if not mine or mine[0].role != args.role:
        log.error("%s (%s) is not a robot of %s", args.id, args.role, config.name)
        return 2
    agent = Agent(args.id)
    resend = max(config.wall_step, 0.1)
    with Bus(args.namespace, connect=[args.connect]) as bus:
        logging.getLogger().addHandler(bus.log_handler(args.id))
        bus.subscribe(f"robot/{args.id}/pose", Pose, agent.on_pose)
        bus.subscribe(f"robot/{args.id}/cmd", Command, agent.on_command)
        bus.subscribe("mission", Mission, agent.on_mission)
        deadline = time.monotonic() + START_TIMEOUT
        world = None
        while world is None and time.monotonic() < deadline:
            world = bus.fetch("world/map", WorldMap, timeout=0.5)
        if world is None:
            log.error("no world answered on world/map within %.0f s", START_TIMEOUT)
            return 1
        truth = parse_map("\n".join(world.rows), "world/map")
        here = agent.wait_cell(None, START_TIMEOUT)
        if here is None:
            log.error("no pose for %s within %.0f s", args.id, START_TIMEOUT)
            return 1
        bus.token(args.id)
        observer = args.role == "observer"
        # every robot's SV is known at the start, the blind actor's too (SPEC §1)
        report = Report(args.id, 0, here, True, sv_states(truth, here))
        while not agent.over.is_set():
            bus.publish(f"robot/{args.id}/report", report)
            try:
                command = agent.commands.get(timeout=resend)
            except queue.Empty:
                continue
            if command.step <= report.step:
                continue  # a repeat of a command already carried out
            bus.publish(f"robot/{args.id}/goto", Goto(args.id, command.step, command.cell))
            cell = agent.wait_cell(command.cell, 2 * config.wall_step + 0.5) or report.cell
            sensed = sv_states(truth, cell) if observer else []
            report = Report(args.id, command.step, cell, cell == command.cell, sensed)
        log.info("mission over")
    return 0
