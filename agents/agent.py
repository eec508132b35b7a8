"""A robot's process: take the step's command, drive there, sense (observers), report.

    python -m agents --id obs2 --role observer --config run.json --namespace NS --connect EP \
        [--port /dev/rfcomm0]

With real motion (`world = "physics"`, or a robot with a `port`) the agent drives its e-puck
over the serial link with the DFL loop of `agents.drive`, on the camera's poses, and stops it
at the end of every step and on every exit it can catch (SIGTERM, SIGINT, errors). With grid
motion it asks the world to move its robot (`Goto`) and waits for the poses to show it there.
Either way the cell it reports is the one its measured pose falls in. Observers read their
SV from the world's map (the simulated radar). A report is repeated until the next command
comes, so a coordinator that joined late, or a lost message, costs time and never a step.
With `coordination = "auction"` there is no coordinator: the agent's own peer (`agents.peer`)
runs the mission loop and bids for its robot's part of each step.
"""

from __future__ import annotations

import argparse
import logging
import queue
import sys
import threading
import time
from dataclasses import replace

import zenoh

from agents.drive import Clock, Driver
from agents.link import EpuckLink, LinkError
from base import logs
from base.bus import Bus, bus_arguments
from base.epuck import FRONT_LEDS
from base.floor import cell_at
from base.grid import Cell, sv_states
from base.launchfile import LaunchConfig
from base.logs import logger
from base.mapfile import parse_map
from base.messages import (
    Command,
    Drive,
    Goto,
    Leds,
    Mission,
    Pose,
    Report,
    WorldMap,
    encode,
)
from base.stopping import leave_on

START_TIMEOUT = 30.0  # seconds to find the world, the robot's port and the first pose
LINK_TIMEOUT = 0.5  # world seconds a command waits for the robot's reply

log = logger("agent")


def cell_of(pose: Pose) -> Cell:
    return cell_at(pose.x, pose.y)


class Agent:
    """The robot's view of the bus: its latest pose, its commands, the mission's end."""

    def __init__(self, robot: str) -> None:
        self.robot = robot
        self.pose: Pose | None = None
        self.arrived = 0.0  # monotonic seconds
        self.leds_wanted: bool | None = None  # what the camera asked for
        self.leds_shown: bool | None = None
        self.moved = threading.Condition()
        self.commands: queue.Queue[Command] = queue.Queue()
        self.over = threading.Event()

    def on_pose(self, _key: str, pose: Pose) -> None:
        if pose.robot == self.robot and not pose.stale:  # a stale pose is no measurement
            with self.moved:
                self.pose = pose
                self.arrived = time.monotonic()
                self.moved.notify_all()

    def on_leds(self, _key: str, message: Leds) -> None:
        if message.robot == self.robot:
            self.leds_wanted = message.on

    def apply_leds(self, link: EpuckLink | None) -> None:
        """Light or darken the front LEDs (A, B, C of `FRONT_LEDS`) as the camera asked."""
        wanted = self.leds_wanted
        if link is None or wanted is None or wanted == self.leds_shown:
            return
        try:
            for n, _ in FRONT_LEDS:
                link.led(n, int(wanted))
            self.leds_shown = wanted
        except LinkError as err:
            log.warning("could not set the LEDs: %s", err)

    def latest(self) -> tuple[Pose | None, float]:
        with self.moved:
            return self.pose, self.arrived

    def on_command(self, _key: str, command: Command) -> None:
        if command.robot == self.robot:
            self.commands.put(command)

    def on_mission(self, _key: str, mission: Mission) -> None:
        if mission.status != "running":
            self.over.set()

    def wait_cell(self, step: int | None, timeout: float) -> Cell | None:
        """The pose's cell once the world says it carried out our move of `step` (any pose
        when None), or at the timeout (a world gone quiet) the newest pose's, if any."""
        with self.moved:
            self.moved.wait_for(
                lambda: self.pose is not None and (step is None or self.pose.moved >= step),
                timeout,
            )
            return None if self.pose is None else cell_of(self.pose)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m agents")
    parser.add_argument("--id", required=True)
    parser.add_argument("--role", required=True, choices=("observer", "actor"))
    bus_arguments(parser)
    parser.add_argument("--port", help="the e-puck's serial port (real motion)")
    parser.add_argument("--json", help="auction mode: the run, as `explore --json` writes it")
    parser.add_argument(
        "--rejoin", action="store_true", help="auction mode: restarted mid-mission, come back in"
    )
    logs.add_argument(parser)
    args = parser.parse_args(argv)
    logs.setup(args.id, args.log_level)
    leave_on(lambda: SystemExit(0))
    config = LaunchConfig.read_json(args.config)
    if config.coordination == "auction":
        # the peer waits on states Zenoh delivers on its own threads: a 0.5 ms GIL switch
        # interval (not 5 ms) wakes it as soon as one is in, as in the coordinator
        sys.setswitchinterval(0.0005)
    mine = [r for r in config.robots if r.id == args.id]
    if not mine or mine[0].role != args.role:
        log.error("%s (%s) is not a robot of %s", args.id, args.role, config.name)
        return 2
    port = args.port or mine[0].port
    if config.kind.wheels and not port:
        log.error("%s: real motion needs the robot's serial port (--port)", args.id)
        return 2
    # its replies awaited LINK_TIMEOUT world seconds (the e-puck's tools' half second in the
    # lab); at least 50 ms of wall time, for a busy machine
    link = EpuckLink(port, timeout=max(LINK_TIMEOUT / config.speed, 0.05)) if port else None
    try:
        if link is not None and not link.connect(time.monotonic() + START_TIMEOUT):
            log.error("cannot open %s within %.0f s", port, START_TIMEOUT)
            return 1
        return run(args, config, link)
    finally:
        if link is not None:
            if not link.halt(within=2.0):  # no watchdog on the robot: never leave it driving
                log.warning("could not stop the robot on exit (%s)", port)
            link.close()


def run(args: argparse.Namespace, config: LaunchConfig, link: EpuckLink | None) -> int:
    agent = Agent(args.id)
    resend = max(config.wall_step, 0.1)
    with Bus.of_process(args, args.id) as bus:
        logging.getLogger().addHandler(bus.log_handler(args.id))
        bus.subscribe(f"robot/{args.id}/pose", Pose, agent.on_pose)
        if config.coordination != "auction":  # there our own peer hands us our commands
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
        bus.subscribe(f"robot/{args.id}/leds", Leds, agent.on_leds)
        here = None
        deadline = time.monotonic() + START_TIMEOUT
        while here is None and time.monotonic() < deadline:  # the camera may need our LEDs
            agent.apply_leds(link)
            here = agent.wait_cell(None, 0.02)
        if here is None:
            log.error("no pose for %s within %.0f s", args.id, START_TIMEOUT)
            return 1
        driver = None
        if link is not None:
            clock = Clock(config.step_time, config.control_period, config.speed)

            def telemetry(sample: Drive) -> None:
                bus.publish(f"robot/{args.id}/drive", sample, block=False)

            driver = Driver(link, clock, agent.latest, telemetry)
            driver.halt()
        if not args.rejoin:  # back in an auction, the peer declares it once counted lost
            bus.token(args.id)
        history: dict[int, Report] = {}  # every report made, for peers that missed one

        def answer(query: zenoh.Query) -> None:
            try:
                step = int(str(query.key_expr).rsplit("/", 1)[1])
            except ValueError:
                return
            if (made := history.get(step)) is not None:
                query.reply(query.key_expr, encode(made))

        bus.serve(f"robot/{args.id}/history/*", answer)
        peer = None
        if config.coordination == "auction":  # no coordinator: we plan our own part
            from agents.peer import Peer

            peer = Peer(
                bus, config, args.id, agent.commands, json_out=args.json, rejoin=args.rejoin
            )
            planning = peer.start()
        observer = args.role == "observer"
        first = 0
        if peer is not None and args.rejoin:  # our first report is our cue: see agents.peer
            deadline = time.monotonic() + START_TIMEOUT
            while not peer.cued.wait(0.1):
                if peer.over.is_set() or time.monotonic() > deadline:
                    log.error("%s cannot rejoin the auction", args.id)
                    return 1
            first = peer.cue - 1
        # every robot's SV is known at the start, the blind actor's too (SPEC §1)
        report = Report(args.id, first, here, True, sv_states(truth, here))
        while not agent.over.is_set() and not (peer is not None and peer.over.is_set()):
            history[report.step] = report
            bus.publish(f"robot/{args.id}/report", report)
            agent.apply_leds(link)
            try:
                command = agent.commands.get(timeout=resend)
            except queue.Empty:
                if driver is not None and report.adrift and driver.halt(within=resend):
                    # its link is back and it stands: it says so, from where it stands now
                    cell = agent.wait_cell(None, resend) or report.cell
                    log.warning(
                        "step %d: the link is back; the robot stopped at %s", report.step, cell
                    )
                    report = replace(report, cell=cell, adrift=False)
                continue
            if command.step <= report.step:
                continue  # a repeat of a command already carried out
            if driver is not None:
                cell = driver.step(command.step, command.cell, args.id) or report.cell
            else:
                bus.publish(f"robot/{args.id}/goto", Goto(args.id, command.step, command.cell))
                # the world's answer, however long a busy machine makes it: a move that timed
                # out here would leave the robot a step behind the plan
                cell = agent.wait_cell(command.step, config.report_timeout) or report.cell
            sensed = sv_states(truth, cell) if observer else []
            adrift = driver is not None and driver.adrift
            if adrift:
                log.warning(
                    "step %d: the link is down: the robot may be driving, blind", command.step
                )
            report = Report(args.id, command.step, cell, cell == command.cell, sensed, adrift)
        if peer is not None:
            planning.join(timeout=2.0)  # it may be saying the mission is over: let it finish
            peer.stopping.set()
        if driver is not None and driver.trouble:
            log.info("link trouble: %s", dict(driver.trouble + link.trouble))
        if peer is not None and peer.cut_off:
            from agents.peer import CUT_OFF

            log.info("left the mission, cut off")
            return CUT_OFF
        log.info("mission over")
    return 0
