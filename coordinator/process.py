"""The coordinator process: the mission loop of `coordinator.mission`, carried out over the bus.

    python -m coordinator --config run.json --namespace NS --connect EP [--json OUT]

Each step it publishes one `Command` per live robot and waits, up to a bound, for every live
robot's `Report`. A robot whose liveliness token vanishes (its process died) is lost at once;
one that reports "not reached" `STUCK_AFTER` steps in a row is stuck, and lost too; one that
misses `MISSES_ALLOWED` reports in a row is lost. Lost robots' cells become obstacles; so does
every cell a lost robot's measured pose touches afterwards (`Wrecks`): a real e-puck whose
agent died keeps its last wheel speeds and drives on until it hits something.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
import time

import numpy as np

from coordinator.mission import SUCCESS, Outcome, Run, run_mission
from coordinator.step import StepPlan, Team
from seeingeye.bus import Bus
from seeingeye.epuck import RADIUS, footprint
from seeingeye.grid import UNKNOWN, Cell, explored_percent, frontier_mask, redundancy_percent
from seeingeye.launchfile import LaunchConfig
from seeingeye.mapfile import format_map
from seeingeye.messages import Command, KnownMap, Mission, Plan, Pose, Report

START_TIMEOUT = 30.0
STUCK_AFTER = 5
MISSES_ALLOWED = 3

log = logging.getLogger("coordinator")


class Reports:
    """The agents' reports by step, and who is alive; waits end on a change or a deadline."""

    def __init__(self, shape: tuple[int, int]) -> None:
        self.by_step: dict[int, dict[str, Report]] = {}
        self.arrived: dict[tuple[int, str], float] = {}  # first arrival, perf_counter seconds
        self.alive: set[str] = set()
        self.shape = shape
        self.refused = 0
        self.gone: set[str] = set()
        self.changed = threading.Condition()

    def on_report(self, _key: str, report: Report) -> None:
        if not self.fits(report):
            self.refused += 1
            if self.refused == 1:
                log.warning("refused a report off the map or with a bad state: %s", report)
            return
        now = time.perf_counter()
        with self.changed:
            self.by_step.setdefault(report.step, {})[report.robot] = report
            self.arrived.setdefault((report.step, report.robot), now)
            self.changed.notify_all()

    def fits(self, report: Report) -> bool:
        """Well-typed is not enough: every cell on the map, every state −1, 0 or 1."""
        rows, cols = self.shape
        cells = [report.cell, *((r, c) for r, c, _ in report.sensed)]
        return (
            report.step >= 0
            and all(0 <= r < rows and 0 <= c < cols for r, c in cells)
            and all(s in (-1, 0, 1) for _, _, s in report.sensed)
        )

    def on_alive(self, name: str, alive: bool) -> None:
        with self.changed:
            if alive:
                self.alive.add(name)
            elif name in self.alive:
                self.alive.discard(name)
                self.gone.add(name)
            self.changed.notify_all()

    def wait(self, step: int, robots: list[str], timeout: float) -> dict[str, Report]:
        """Reports of `step` from `robots`, once all are in or gone, or at the deadline."""

        def ready() -> bool:
            got = self.by_step.get(step, {})
            return all(r in got or r in self.gone for r in robots)

        with self.changed:
            self.changed.wait_for(ready, timeout)
            return dict(self.by_step.get(step, {}))


class Wrecks:
    """The cells lost robots' bodies have touched, from their poses, since they were lost."""

    def __init__(self, bus: Bus, shape: tuple[int, int], noise: float = 0.0) -> None:
        self.bus = bus
        self.shape = shape
        # a noisy pose must not make a still robot touch its neighbours: the body is taken
        # smaller by the camera's error bound
        self.radius = max(RADIUS - noise, 0.005)
        self.cells: set[Cell] = set()
        self.fresh: set[Cell] = set()  # not yet handed to the mission loop
        self.watched: set[str] = set()
        self.lock = threading.Lock()

    def watch(self, robot: str) -> None:
        if robot not in self.watched:
            self.watched.add(robot)
            self.bus.subscribe(f"robot/{robot}/pose", Pose, self.on_pose)

    def on_pose(self, _key: str, pose: Pose) -> None:
        rows, cols = self.shape
        touched = {
            c
            for c in footprint(pose.x, pose.y, self.radius)
            if 0 <= c[0] < rows and 0 <= c[1] < cols and c not in self.cells
        }
        if touched:
            with self.lock:
                self.cells |= touched
                self.fresh |= touched

    def take(self, keep_clear: set[Cell]) -> list[Cell]:
        """The cells touched since the last call, except those live robots stand in."""
        with self.lock:
            new = sorted(self.fresh - keep_clear)
            self.fresh &= keep_clear  # a cell a live robot leaves later still counts
        return new


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m coordinator")
    parser.add_argument("--config", required=True)
    parser.add_argument("--namespace", required=True)
    parser.add_argument("--connect", required=True)
    parser.add_argument("--json", help="write the run as `seeingeye explore --json` does")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="coordinator: %(message)s")
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    # Zenoh delivers on its own threads; a 0.5 ms GIL switch interval (not 5 ms) lets the step
    # loop wake as soon as the last report is in (shared/notes/zenoh.md measured the same)
    sys.setswitchinterval(0.0005)
    config = LaunchConfig.read_json(args.config)
    latency: list[float] = []
    with Bus(args.namespace, connect=[args.connect]) as bus:
        logging.getLogger().addHandler(bus.log_handler("coordinator"))
        stuck: set[str] = set()
        run = coordinate(bus, config, latency, stuck)
        final = Mission(
            run.steps,
            run.status,
            run.eta[-1],
            [],
            run.lost,
            actor_moves=run.actor_moves,
            stuck=sorted(stuck),
        )
        for _ in range(5):  # the launcher and the agents stop on this; say it more than once
            bus.publish("mission", final)
            time.sleep(0.05)
    log.info(
        "%s after %d steps, η = %.1f %%, lost: %s",
        run.status,
        run.steps,
        run.eta[-1],
        ", ".join(run.lost) or "none",
    )
    if args.json:
        from seeingeye.commands.explore import run_json
        from seeingeye.commands.output import write_json

        data = run_json(run, config.actor_robot is not None)
        data["coordinator_latency_ms"] = latency
        write_json(args.json, data)
    return 0 if run.status in SUCCESS else 1


def coordinate(bus: Bus, config: LaunchConfig, latency: list[float], stuck: set[str]) -> Run:
    """Gather the first reports, then run the mission loop with commands and reports.

    `latency` collects, per step, the milliseconds from the last report of the previous step
    arriving to the last command of this one being sent; `stuck` collects the robots declared
    stuck."""
    lost: set[str] = set()
    shape = config.truth().shape
    reports = Reports(shape)
    bus.subscribe("robot/*/report", Report, reports.on_report)
    bus.watch_alive(reports.on_alive)
    bus.token("coordinator")
    robots = [r.id for r in config.robots]
    first = reports.wait(0, robots, START_TIMEOUT)
    missing = [r for r in robots if r not in first]
    if missing:
        log.warning("no first report from %s: lost", ", ".join(missing))
    cells = {r.id: r.start for r in config.robots}
    cells.update({rid: rep.cell for rid, rep in first.items()})
    sensed = [s for rep in first.values() for s in rep.sensed]
    not_reached: dict[str, int] = dict.fromkeys(robots, 0)
    misses: dict[str, int] = dict.fromkeys(robots, 0)
    bound = 3 * config.wall_step + config.report_timeout
    actor = config.actor_robot
    wrecks = Wrecks(bus, shape, config.pose_noise)

    explored = [0]

    pending: list[tuple[int, Team, StepPlan]] = []

    def hold(step: int, team: Team, plan: StepPlan) -> None:
        pending[:] = [(step, team, plan)]  # published right after the step's commands

    def announce(step: int, team: Team, plan: StepPlan) -> None:
        """The map, plan and mission of a step, for the launcher, the recorder and the views."""
        distance = -1
        if team.actor is not None and team.goal is not None:
            distance = abs(team.actor[0] - team.goal[0]) + abs(team.actor[1] - team.goal[1])
        bus.publish("map", KnownMap(step, format_map(team.known)))
        who = {cell: rid for rid, cell in cells.items()}
        count = int(np.count_nonzero(team.known != UNKNOWN))
        gamma = redundancy_percent(step, count - explored[0], len(team.observers))
        explored[0] = count
        frontier = np.argwhere(frontier_mask(team.known))
        bus.publish(
            "plan",
            Plan(
                step,
                [who.get(c, "?") for c in team.observers],
                [t if t is not None else (-1, -1) for t in plan.targets],
                [p.cells if p is not None else [] for p in plan.paths],
                [(int(r), int(c)) for r, c in frontier],
                team.goal,
                explored_percent(team.known),
                gamma,
            ),
        )
        bus.publish(
            "mission",
            Mission(
                step,
                "running",
                explored_percent(team.known),
                sorted(reports.alive & set(robots) - lost),
                sorted((reports.gone & set(robots)) | lost),
                actor_distance=distance,
                stuck=sorted(stuck),
            ),
        )

    def execute(step: int, commands: dict[str, Cell], plan: StepPlan) -> Outcome:
        targets = dict(
            zip(
                [o for o in commands if o != getattr(actor, "id", None)], plan.targets, strict=False
            )
        )
        for robot, cell in commands.items():
            bus.publish(f"robot/{robot}/cmd", Command(robot, step, cell, targets.get(robot)))
        sent = time.perf_counter()
        previous = [reports.arrived.get((step - 1, r)) for r in commands]
        if all(t is not None for t in previous):
            latency.append(1e3 * (sent - max(previous)))  # type: ignore[type-var]
        for held in pending:  # off the critical path: after the commands, before the reports
            announce(*held)
        pending.clear()
        got = reports.wait(step, list(commands), bound)
        outcome = Outcome({}, [])
        for robot, cell in commands.items():
            report = got.get(robot)
            if robot in reports.gone:
                outcome.lost.append(robot)
                log.warning("step %d: %s is gone (liveliness)", step, robot)
                continue
            if report is None:
                misses[robot] += 1
                if misses[robot] >= MISSES_ALLOWED:
                    outcome.lost.append(robot)
                    outcome.blocked.append(cell)  # it may have got there before it went quiet
                    log.warning("step %d: %s missed %d reports: lost", step, robot, misses[robot])
                continue
            misses[robot] = 0
            outcome.cells[robot] = report.cell
            outcome.sensed.extend(report.sensed)
            moving = cell != cells[robot]
            # a robot held up by another that stayed in its way is not itself stuck
            blocked = any(r != robot and got[r].cell == cell for r in commands if r in got)
            if not moving or report.reached:
                not_reached[robot] = 0
            elif not blocked:
                not_reached[robot] += 1
            if not_reached[robot] >= STUCK_AFTER:
                outcome.lost.append(robot)
                stuck.add(robot)
                log.warning("step %d: %s failed to move %d times: stuck", step, robot, STUCK_AFTER)
        cells.update(outcome.cells)
        lost.update(outcome.lost)
        for robot in lost:
            wrecks.watch(robot)
        alive_cells = {c for r, c in cells.items() if r not in lost}
        touched = wrecks.take(alive_cells)
        if touched:
            log.info("step %d: lost robots touched %s: obstacles", step, touched)
        outcome.blocked.extend(touched)
        return outcome

    run = run_mission(
        shape,
        Outcome(cells, sensed, missing),
        [o.id for o in config.observers],
        config.policy,
        execute,
        actor=actor.id if actor else None,
        goal=config.goal,
        max_steps=config.max_steps,
        on_step=hold,
    )
    for held in pending:  # the last step's plan had no commands to follow
        announce(*held)
    return run
