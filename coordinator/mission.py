"""The paper's outer loop, whoever moves the robots: plan a step, have it carried out, fuse.

`run_mission` is the one loop both the in-process step simulator and the coordinator process
run. What differs is the `Executor`: the step simulator moves robots and senses the true map
itself; the coordinator process publishes commands and gathers the agents' reports. The loop
owns the rules of SPEC §3–4: fusion, the metrics, when a mission ends, and (beyond the paper)
robots that are lost mid-mission, whose last cells become obstacles.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from coordinator.planning import shortest_path
from coordinator.step import Policy, StepPlan, Team, plan_step
from seeingeye.grid import OBSTACLE, UNKNOWN, Cell, explored_percent, redundancy_percent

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
) -> Run:
    """Run the outer loop from the robots' first reports (`start`) to the mission's end.
    `planner` decides each step (default: `plan_step` here; the auction's peers plan it over
    the bus, and must reach the same plan)."""
    known = np.full(shape, UNKNOWN, dtype=np.int8)
    fuse(known, start.sensed)
    cells = dict(start.cells)
    team_ids = [o for o in observers if o not in start.lost]
    lost = list(start.lost)
    wrecks: list[Cell] = [cells[r] for r in start.lost if r in cells]  # lost robots' cells

    eta, gamma, positions = [explored_percent(known)], [0.0], [dict(cells)]
    potential: np.ndarray | None = None
    actor_moves = 0
    step = 0
    status = MAX_STEPS
    recent: set[tuple[tuple[Cell, ...], Cell | None]] = set()
    while True:
        if actor is not None and actor in lost:
            status = ACTOR_LOST
            break
        if not team_ids:
            status = NO_OBSERVERS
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
        here = [cells[o] for o in team_ids]
        state = (tuple(here), actor_cell)
        if policy.algorithm != "EB" and state in recent:
            status = STALLED
            break
        recent.add(state)
        team = Team(seen, here, actor_cell, goal, potential)
        if planner is None:
            plan = plan_step(team, policy)
        else:
            plan = planner(step + 1, team, list(team_ids), policy)
        if on_step is not None:
            on_step(step, team, plan)
        if plan.explored:
            if actor is None:
                status = EXPLORED
                break
            assert actor_cell is not None and goal is not None
            if shortest_path(seen, actor_cell, goal, role="actor", method=policy.method) is None:
                status = UNREACHABLE
                break
        if step >= max_steps:
            break
        potential = plan.potential
        commands = dict(zip(team_ids, plan.observers_next, strict=True))
        if actor is not None and plan.actor_next is not None:
            commands[actor] = plan.actor_next
        outcome = execute(step + 1, commands, plan)
        step += 1
        new = fuse(known, outcome.sensed)
        if actor is not None and outcome.cells.get(actor, actor_cell) != actor_cell:
            actor_moves += 1
        cells.update(outcome.cells)
        for robot in outcome.lost:
            if robot not in lost:
                lost.append(robot)
                wrecks.append(cells[robot])
        wrecks.extend(c for c in outcome.blocked if c not in wrecks)
        team_ids = [o for o in team_ids if o not in lost]
        eta.append(explored_percent(known))
        gamma.append(redundancy_percent(step, new, len(team_ids)))
        positions.append({r: c for r, c in cells.items() if r not in lost})
        failed = any(outcome.cells.get(r, cells[r]) != c for r, c in commands.items())
        if new or outcome.lost or outcome.blocked or failed:
            # the map changed (a wreck drove on), or a move failed: not a cycle of the plan
            recent.clear()
    return Run(status, step, eta, gamma, positions, known, actor_moves, lost)
