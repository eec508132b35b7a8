"""The coordinator process: the mission loop of `coordinator.mission`, carried out over the bus.

    python -m coordinator --config run.json --namespace NS --connect EP [--json OUT]

Each step it publishes one `Command` per live robot and waits, up to a bound, for every live
robot's `Report`; `coordinator.referee` turns the reports into the step's outcome (the loss
rules, lost robots' wrecks) and announces the step.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path

from base import logs
from base.bus import Bus, bus_arguments
from base.grid import Cell
from base.launchfile import LaunchConfig
from base.logs import logger
from base.messages import Command, Report
from base.stopping import leave_on
from coordinator.mission import SUCCESS, Outcome, Progress, Run, run_mission
from coordinator.referee import Referee, Reports, first_reports
from coordinator.step import StepPlan, Team

START_TIMEOUT = 30.0

log = logger("coordinator")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m coordinator")
    bus_arguments(parser)
    parser.add_argument("--json", help="write the run as `seeingeye explore --json` does")
    parser.add_argument(
        "--checkpoint", help="the loop's state, written before every step; resumed from if there"
    )
    logs.add_argument(parser)
    args = parser.parse_args(argv)
    logs.setup("coordinator", args.log_level)
    leave_on(lambda: SystemExit(143))
    # Zenoh delivers on its own threads; a 0.5 ms GIL switch interval (not 5 ms) lets the step
    # loop wake as soon as the last report is in (shared/notes/zenoh.md measured the same)
    sys.setswitchinterval(0.0005)
    config = LaunchConfig.read_json(args.config)
    latency: list[float] = []
    with Bus.of_process(args, "coordinator") as bus:
        logging.getLogger().addHandler(bus.log_handler("coordinator"))
        run, referee = coordinate(bus, config, latency, args.checkpoint)
        final = referee.final(run)
    if args.checkpoint:  # the launcher reads it: a mission that ended is not restarted
        Path(f"{args.checkpoint}.final").write_text(json.dumps(asdict(final)), encoding="utf-8")
    log.info(
        "%s after %d steps, η = %.1f %%, lost: %s",
        run.status,
        run.steps,
        run.eta[-1],
        ", ".join(run.lost) or "none",
    )
    if args.json:
        from base.files import write_json
        from coordinator.mission import run_json

        data = run_json(run, config.actor_robot is not None)
        data["coordinator_latency_ms"] = latency
        write_json(args.json, data)
    return 0 if run.status in SUCCESS else 1


def coordinate(
    bus: Bus, config: LaunchConfig, latency: list[float], checkpoint: str | None = None
) -> tuple[Run, Referee]:
    """Gather the first reports, then run the mission loop with commands and reports.

    `latency` collects, per step, the milliseconds from the last report of the previous step
    arriving to the last command of this one being sent. With `checkpoint`, the loop's state
    is written there before every step, and a coordinator that finds one (its predecessor
    died) carries on from it: it plans the step again — the same plan, from the same state —
    and sends the same commands, which agents that carried them out already take as repeats."""
    shape = config.truth().shape
    reports = Reports(shape)
    bus.subscribe("robot/*/report", Report, reports.on_report)
    bus.watch_alive(reports.on_alive)
    bus.token("coordinator")
    journal = Checkpoints(checkpoint) if checkpoint else None
    saved = journal.read() if journal is not None else None
    if saved is not None:
        resume: Progress | None = Progress.from_json(saved["progress"])
        cells, start = dict(resume.cells), Outcome({}, [])
        log.info("resuming from the checkpoint before step %d", resume.step + 1)
    else:
        resume = None
        cells, start = first_reports(reports, config, START_TIMEOUT)
    referee = Referee(bus, config, reports, cells, rejoin=True)
    if saved is not None:
        referee.restore(saved["referee"])

    def save(progress: Progress) -> None:
        assert journal is not None
        journal.write({"progress": progress.to_json(), "referee": referee.to_json()})

    bound = 3 * config.wall_step + config.report_timeout
    actor = config.actor_robot
    pending: list[tuple[int, Team, StepPlan]] = []

    def hold(step: int, team: Team, plan: StepPlan) -> None:
        pending[:] = [(step, team, plan)]  # published right after the step's commands

    def execute(step: int, commands: dict[str, Cell], plan: StepPlan) -> Outcome:
        targets = dict(
            zip(
                [o for o in commands if o != getattr(actor, "id", None)], plan.targets, strict=False
            )
        )
        referee.await_camera(step)
        for robot, cell in commands.items():
            bus.publish(f"robot/{robot}/cmd", Command(robot, step, cell, targets.get(robot)))
        sent = time.perf_counter()
        previous = [reports.arrived.get((step - 1, r)) for r in commands]
        if all(t is not None for t in previous):
            latency.append(1e3 * (sent - max(previous)))  # type: ignore[type-var]
        for held in pending:  # off the critical path: after the commands, before the reports
            referee.announce(*held)
        pending.clear()
        return referee.judge(step, commands, reports.wait(step, list(commands), bound))

    run = run_mission(
        shape,
        start,
        [o.id for o in config.observers],
        config.policy,
        execute,
        actor=actor.id if actor else None,
        goal=config.goal,
        max_steps=config.max_steps,
        on_step=hold,
        resume=resume,
        checkpoint=save if checkpoint else None,
        may_return=referee.may_return,
        await_return=referee.await_return,
    )
    for held in pending:  # the last step's plan had no commands to follow
        referee.announce(*held)
    return run, referee


class Checkpoints:
    """The loop's state before every step, in a file that a restarted coordinator resumes
    from. The history (every step's positions, η, γ and the map's cells it changed: the
    lists that only grow) is appended to `<path>.steps`, a line a step; the rest, with the
    history's length, replaces `<path>` whole. A step's checkpoint costs what changed, not
    the mission so far (written whole, it took 53 ms at step 3300 of 20 robots on 10⁵ cells;
    with the map compressed whole each step, 1 ms there at rest and 4.5 ms in a loaded mission,
    growing with the map)."""

    HISTORY = ("positions", "eta", "gamma", "changes")

    def __init__(self, path: str) -> None:
        self.path = Path(path)
        self.steps = Path(f"{path}.steps")
        self.written = 0  # history lines in `steps` that the state file counts

    def read(self) -> dict | None:
        """A predecessor's checkpoint, or None (none yet, or unreadable: then we start
        afresh); either way the history file then holds what the state counts, no more."""
        data = None
        lines: list[str] = []
        if self.path.exists():
            try:
                data = json.loads(self.path.read_text(encoding="utf-8"))
                progress = data["progress"]
                count = int(progress.pop("history"))
                lines = self.steps.read_text(encoding="utf-8").splitlines()[:count]
                if len(lines) < count:
                    raise ValueError(f"{self.steps.name} holds {len(lines)} of {count} steps")
                rows = [json.loads(line) for line in lines]
                for i, key in enumerate(self.HISTORY):
                    progress[key] = [row[i] for row in rows]
                Progress.from_json(progress)
            except (OSError, ValueError, KeyError, TypeError, IndexError) as err:
                log.warning(
                    "cannot resume from %s (%s): starting from the first reports", self.path, err
                )
                data, lines = None, []
        self.steps.write_text("".join(f"{line}\n" for line in lines), encoding="utf-8")
        self.written = len(lines)
        return data

    def write(self, data: dict) -> None:
        """The state `{"progress": …, "referee": …}`; its history's new steps appended."""
        progress = data["progress"]
        history = [progress.pop(key) for key in self.HISTORY]
        count = len(history[0])
        if count < self.written:  # a history that shrank: not the loop's, but written right
            self.steps.write_text("", encoding="utf-8")
            self.written = 0
        new = zip(*(column[self.written :] for column in history), strict=True)
        with self.steps.open("a", encoding="utf-8") as f:
            f.writelines(json.dumps(row) + "\n" for row in new)
        self.written = progress["history"] = count
        part = Path(f"{self.path}.part")
        part.write_text(json.dumps(data), encoding="utf-8")
        os.replace(part, self.path)  # whole or not at all, whenever we die
