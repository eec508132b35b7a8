"""The paper's outer loop, whoever moves the robots: plan a step, have it carried out, fuse.

`run_mission` is the one loop both the in-process step simulator and the coordinator process
run. What differs is the `Executor`: the step simulator moves robots and senses the true map
itself; the coordinator process publishes commands and gathers the agents' reports. The loop
owns the rules of SPEC §3–4: fusion, the metrics, when a mission ends, and (beyond the paper)
robots that are lost mid-mission, whose last cells become obstacles.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from base.grid import FREE, OBSTACLE, UNKNOWN, Cell, explored_percent, redundancy_percent
from base.mapfile import format_map
from base.policy import Policy
from coordinator.algorithm import exploration
from coordinator.cp import Commitment
from coordinator.incremental import INCREMENTAL_CELLS, PlanState
from coordinator.planning import shortest_path
from coordinator.step import StepPlan, Team, plan_step

#: Why a mission ended.
EXPLORED = "explored"  # no frontier left (exploration without an actor)
REACHED = "reached"  # the actor is on the goal
UNREACHABLE = "goal-unreachable"  # no frontier left and no known route to the goal
STALLED = "stalled"  # a state came back with nothing new seen and every move carried out:
# the plan is deterministic, so the steps would cycle forever
MAX_STEPS = "max-steps"  # the step guard
NO_OBSERVERS = "no-observers"  # every observer was lost
ACTOR_LOST = "actor-lost"  # the actor was lost
SUCCESS = (EXPLORED, REACHED)

Sensed = list[tuple[int, int, int]]  # (row, col, state) triples


@dataclass
class Outcome:
    """What became of one step: every robot's cell afterwards, what was sensed, who was lost."""

    cells: dict[str, Cell]
    sensed: Sensed
    lost: list[str] = field(default_factory=list)
    blocked: list[Cell] = field(default_factory=list)  # more cells a lost robot may hold
    rejoined: list[str] = field(default_factory=list)  # lost robots that are back
    freed: list[Cell] = field(default_factory=list)  # cells no longer held for a lost robot


class Executor(Protocol):
    def __call__(self, step: int, commands: dict[str, Cell], plan: StepPlan) -> Outcome: ...


class Planner(Protocol):
    """Step `step`'s plan for the team, the observers' ids in the team's order."""

    def __call__(self, step: int, team: Team, observers: list[str], policy: Policy) -> StepPlan: ...


@dataclass
class Run:
    """A finished mission: the figures of SPEC §3 and §4.6 and the robots' cells at every step."""

    status: str
    steps: int
    eta: list[float]
    gamma: list[float]
    positions: list[dict[str, Cell]]
    known: np.ndarray
    actor_moves: int = 0
    lost: list[str] = field(default_factory=list)

    def eta_at(self, step: int) -> float:
        """η(step), holding the last value once the run has ended."""
        return self.eta[min(step, len(self.eta) - 1)]


def fuse(known: np.ndarray, sensed: Sensed) -> int:
    """Write sensed cells into the known map; return how many were unknown before."""
    new = 0
    for r, c, state in sensed:
        if known[r, c] == UNKNOWN:
            new += 1
        known[r, c] = state
    return new


@dataclass
class Progress:
    """Everything the loop carries from one step to the next: a mission can stop here and
    go on later, in another process (a restarted coordinator's checkpoint)."""

    known: np.ndarray
    cells: dict[str, Cell]
    team_ids: list[str]
    lost: list[str]
    wrecks: list[Cell]  # lost robots' cells and what their bodies touched: obstacles
    eta: list[float]
    gamma: list[float]
    positions: list[dict[str, Cell]]
    potential: np.ndarray | None = None
    actor_moves: int = 0
    step: int = 0
    recent: set[tuple] = field(default_factory=set)
    escaping: bool = False  # a cycle was caught: EB moves the observers until a new cell
    targets: dict[str, Cell | None] = field(default_factory=dict)  # CP's, of the last step
    unknown_then: int = -1  # the unknown cells CP's targets were chosen on
    # `positions` as written, a step a string: only the new steps are written each time
    _written: list[str] = field(default_factory=list, repr=False, compare=False)
    # the map's changes as written, a step a string ("index state;…"), and the map they add
    # up to: a step writes the cells it changed, not the map
    _changes: list[str] = field(default_factory=list, repr=False, compare=False)
    _written_map: np.ndarray | None = field(default=None, repr=False, compare=False)

    def commitment(self) -> Commitment | None:
        """CP's targets of the last step for the team as it is now."""
        if not self.targets:
            return None
        return Commitment(tuple(self.targets.get(o) for o in self.team_ids), self.unknown_then)

    @staticmethod
    def first(shape: tuple[int, int], start: Outcome, observers: list[str]) -> Progress:
        """The state before step 1, from the robots' first reports."""
        known = np.full(shape, UNKNOWN, dtype=np.int8)
        fuse(known, start.sensed)
        cells = dict(start.cells)
        return Progress(
            known,
            cells,
            [o for o in observers if o not in start.lost],
            list(start.lost),
            [cells[r] for r in start.lost if r in cells],
            [explored_percent(known)],
            [0.0],
            [dict(cells)],
        )

    def stalled(
        self,
        state: tuple,
        policy: Policy,
        may_return: Callable[[], bool] | None,
    ) -> bool:
        """Whether the robots' cells come back with nothing revealed in between (C, NC, MA and
        NMA are functions of the known map and those cells: the run would cycle for ever;
        CP's state holds its targets too).
        Not while a lost robot may return; with `policy.escape`, EB's potentials take the
        observers out of the cycle instead."""
        if exploration(policy.algorithm).stalls and not self.escaping and state in self.recent:
            if may_return is not None and may_return():
                self.recent.clear()
            elif policy.escape:
                self.escaping = True
            else:
                return True
        self.recent.add(state)
        return False

    def carried_out(
        self, outcome: Outcome, commands: dict[str, Cell], observers: list[str], actor: str | None
    ) -> None:
        """A step's outcome into the state: what was sensed, who moved, who was lost or came
        back, the cells now held as obstacles, and the metrics."""
        cells, lost, wrecks = self.cells, self.lost, self.wrecks
        actor_cell = cells.get(actor) if actor is not None else None
        self.step += 1
        new = fuse(self.known, outcome.sensed)
        if actor is not None and outcome.cells.get(actor, actor_cell) != actor_cell:
            self.actor_moves += 1
        take_back(outcome, lost, cells, wrecks)
        for robot in outcome.lost:
            if robot not in lost:
                lost.append(robot)
                wrecks.append(cells[robot])
        wrecks.extend(c for c in outcome.blocked if c not in wrecks)
        self.team_ids = [o for o in observers if o not in lost]
        self.eta.append(explored_percent(self.known))
        self.gamma.append(redundancy_percent(self.step, new, len(self.team_ids)))
        self.positions.append({r: c for r, c in cells.items() if r not in lost})
        failed = any(outcome.cells.get(r, cells[r]) != c for r, c in commands.items())
        if new or outcome.lost or outcome.blocked or outcome.rejoined or failed:
            # the map changed (a wreck drove on), or a move failed: not a cycle of the plan
            self.recent.clear()
        if new:
            self.escaping = False

    def to_json(self) -> dict:
        """As JSON, in time that grows with the steps only where the history must: each
        step's positions and the map's cells it changed are made once (a checkpoint is made
        every step, and appends only the steps that are new)."""
        written, changes = self._written, self._changes
        if len(written) > len(self.positions):  # a history that shrank: made again whole
            written.clear()
            changes.clear()
            self._written_map = None
        fresh = len(self.positions) - len(written)
        for robots in self.positions[len(written) :]:
            written.append(";".join(f"{r} {c[0]} {c[1]}" for r, c in robots.items()))
            changes.append("")
        then = self._written_map
        if then is None:
            then = np.full(self.known.shape, UNKNOWN, dtype=np.int8)
        changed = np.flatnonzero(self.known != then)
        # the loop changes the map only with a step; else the change waits for the next one
        if changed.size and fresh:
            states = self.known.ravel()[changed].tolist()
            pairs = zip(changed.tolist(), states, strict=True)
            changes[-1] = ";".join(f"{i} {v}" for i, v in pairs)
            then = self.known.copy()
        self._written_map = then
        return {
            "shape": list(self.known.shape),
            "changes": list(changes),
            "cells": {r: list(c) for r, c in self.cells.items()},
            "team_ids": list(self.team_ids),  # copies: a peer serves this state later
            "lost": list(self.lost),
            "wrecks": [list(c) for c in self.wrecks],
            "eta": list(self.eta),
            "gamma": list(self.gamma),
            "positions": list(written),
            "potential": None if self.potential is None else self.potential.tolist(),
            "actor_moves": self.actor_moves,
            "step": self.step,
            "recent": [_state_json(state) for state in self.recent],
            "escaping": self.escaping,
            "targets": {r: list(c) if c else None for r, c in self.targets.items()},
            "unknown_then": self.unknown_then,
        }

    @staticmethod
    def from_json(data: dict) -> Progress:
        def cell(value: list[int]) -> Cell:
            return int(value[0]), int(value[1])

        def robots(text: str) -> dict[str, Cell]:
            return {
                r: (int(a), int(b))
                for r, a, b in (item.split(" ") for item in text.split(";") if item)
            }

        known = np.full([int(n) for n in data["shape"]], UNKNOWN, dtype=np.int8)
        flat = known.ravel()
        changes = [str(text) for text in data["changes"]]
        if len(changes) != len(data["positions"]):
            raise ValueError(f"{len(changes)} map changes for {len(data['positions'])} steps")
        for text in changes:
            for item in text.split(";") if text else ():
                index, state = (int(n) for n in item.split(" "))
                if not 0 <= index < flat.size or state not in (UNKNOWN, FREE, OBSTACLE):
                    raise ValueError(f"map change {item!r}: no cell of the map, or no state")
                flat[index] = state
        progress = Progress(
            known,
            {r: cell(c) for r, c in data["cells"].items()},
            list(data["team_ids"]),
            list(data["lost"]),
            [cell(c) for c in data["wrecks"]],
            [float(v) for v in data["eta"]],
            [float(v) for v in data["gamma"]],
            [robots(text) for text in data["positions"]],
            None if data["potential"] is None else np.asarray(data["potential"], dtype=float),
            int(data["actor_moves"]),
            int(data["step"]),
            {_state_of(state) for state in data["recent"]},
            bool(data.get("escaping", False)),
            {r: cell(c) if c else None for r, c in data.get("targets", {}).items()},
            int(data.get("unknown_then", -1)),
        )
        progress._changes = changes
        progress._written = [str(text) for text in data["positions"]]
        progress._written_map = known.copy()
        return progress


def _state_json(state: tuple) -> list:
    """A stall detector's state as JSON: the observers' cells, the actor's, then CP's
    targets (a list of cells or nulls)."""
    here, actor, *extras = state
    out = [[list(c) for c in here], list(actor) if actor else None]
    out += [[list(c) if c else None for c in extra] for extra in extras]
    return out


def _state_of(data: list) -> tuple:
    def cell(value: list[int] | None) -> Cell | None:
        return None if value is None else (int(value[0]), int(value[1]))

    here = tuple(cell(c) for c in data[0])
    return (here, cell(data[1]), *(tuple(cell(c) for c in extra) for extra in data[2:]))


def take_back(
    outcome: Outcome, lost: list[str], cells: dict[str, Cell], wrecks: list[Cell]
) -> None:
    """The outcome's robots that rejoined are robots again, where they now are; the cells
    made obstacles for them are freed."""
    for robot in outcome.rejoined:  # its cell is a robot's again, not a wreck's
        if robot in lost:
            lost.remove(robot)
            if cells.get(robot) in wrecks:
                wrecks.remove(cells[robot])
    for cell in outcome.freed:
        if cell in wrecks:
            wrecks.remove(cell)
    cells.update(outcome.cells)


def run_mission(
    shape: tuple[int, int],
    start: Outcome,
    observers: list[str],
    policy: Policy,
    execute: Executor,
    *,
    actor: str | None = None,
    goal: Cell | None = None,
    max_steps: int = 5000,
    on_step: Callable[[int, Team, StepPlan], None] | None = None,
    planner: Planner | None = None,
    resume: Progress | None = None,
    checkpoint: Callable[[Progress], None] | None = None,
    may_return: Callable[[], bool] | None = None,
    await_return: Callable[[int, list[str]], Outcome] | None = None,
    incremental: bool = True,
) -> Run:
    """Run the outer loop from the robots' first reports (`start`) to the mission's end.
    `planner` decides each step (default: `plan_step` here; the auction's peers plan it over
    the bus, and must reach the same plan). `checkpoint` sees the loop's state before every
    step; `resume` starts from such a state (then `start` is not used). While `may_return`
    says a lost robot may yet come back, a state seen before is no stall: its return would
    change the plan. With the actor or every observer lost, `await_return(step, needed)` may
    bring robots back (a cut link that returns) before the mission ends; no step is counted
    meanwhile. With `incremental` (the default) planning on a map of `INCREMENTAL_CELLS` or
    more keeps its state from one step to the next (`incremental.PlanState`); without, every
    step starts from scratch."""
    p = resume if resume is not None else Progress.first(shape, start, observers)
    known, cells, lost, wrecks, recent = p.known, p.cells, p.lost, p.wrecks, p.recent
    # not in the progress: a resumed loop makes its own; on small maps planning afresh is sooner
    big = shape[0] * shape[1] >= INCREMENTAL_CELLS
    kept = PlanState() if incremental and big else None
    status = MAX_STEPS
    while True:
        if checkpoint is not None:
            checkpoint(p)
        if (actor is not None and actor in lost) or not p.team_ids:
            needed = [actor] if actor is not None and actor in lost else observers
            if await_return is not None and (back := await_return(p.step, needed)).rejoined:
                take_back(back, lost, cells, wrecks)
                p.team_ids = [o for o in observers if o not in lost]
                recent.clear()
                continue
            status = ACTOR_LOST if actor is not None and actor in lost else NO_OBSERVERS
            break
        actor_cell = cells[actor] if actor is not None else None
        if actor_cell is not None and actor_cell == goal:
            status = REACHED
            break
        seen = known
        if wrecks:
            seen = known.copy()
            for cell in wrecks:
                seen[cell] = OBSTACLE
        here = [cells[o] for o in p.team_ids]
        commits = exploration(policy.algorithm).commits
        commitment = p.commitment() if commits else None
        state: tuple = (tuple(here), actor_cell)
        if commitment is not None:
            state += (commitment.targets,)
        if p.stalled(state, policy, may_return):
            status = STALLED
            break
        team = Team(seen, here, actor_cell, goal, p.potential, commitment, kept)
        active = replace(policy, algorithm="EB") if p.escaping else policy
        if planner is None:
            plan = plan_step(team, active)
        else:
            plan = planner(p.step + 1, team, list(p.team_ids), active)
        if on_step is not None:
            on_step(p.step, team, plan)
        if plan.explored:
            if actor is None:
                status = EXPLORED
                break
            assert actor_cell is not None and goal is not None
            if shortest_path(seen, actor_cell, goal, role="actor", method=policy.method) is None:
                status = UNREACHABLE
                break
        if p.step >= max_steps:
            break
        p.potential = plan.potential
        if commits:
            p.targets = dict(zip(p.team_ids, plan.targets, strict=True))
            p.unknown_then = int(np.count_nonzero(seen == UNKNOWN))
        commands = dict(zip(p.team_ids, plan.observers_next, strict=True))
        if actor is not None and plan.actor_next is not None:
            commands[actor] = plan.actor_next
        p.carried_out(execute(p.step + 1, commands, plan), commands, observers, actor)
    return Run(status, p.step, p.eta, p.gamma, p.positions, known, p.actor_moves, lost)


def run_json(result: Run, with_actor: bool) -> dict[str, object]:
    """A run as JSON: its status, N, η, γ, every robot's cell ⟨k, j⟩ at every step, the
    known map; with an actor, NA and PA."""
    data: dict[str, object] = {
        "status": result.status,
        "N": result.steps,
        "eta": result.eta,
        "gamma": result.gamma,
        "steps": [
            {"robots": {rid: [r + 1, c + 1] for rid, (r, c) in robots.items()}}
            for robots in result.positions
        ],
        "known": format_map(result.known),
    }
    if with_actor:
        data["NA"] = result.steps if result.status == REACHED else None
        data["PA"] = result.actor_moves
    return data
