"""The step simulator: the paper's exploration loop in one process, no clock, no physics.

Each step the coordinator's `plan_step` decides, the robots move exactly to their next
cells, and every observer senses its SV from the true map.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from coordinator.planning import shortest_path
from coordinator.step import Policy, StepPlan, Team, plan_step
from seeingeye.grid import UNKNOWN, Cell, explored_percent, redundancy_percent, sense
from sim.scenario import Scenario

#: Why a run ended.
EXPLORED = "explored"  # no frontier left (exploration without an actor)
REACHED = "reached"  # the actor is on the goal
UNREACHABLE = "goal-unreachable"  # exploration complete, no route to the goal exists
STALLED = "stalled"  # a state came back with nothing new seen: the steps would cycle forever
MAX_STEPS = "max-steps"  # the --max-steps guard


@dataclass
class Run:
    """A finished run: the figures of SPEC §3 and §4.6 and the robots' cells at every step."""

    status: str
    steps: int
    eta: list[float]
    gamma: list[float]
    positions: list[dict[str, Cell]]
    known: np.ndarray
    actor_moves: int = 0

    def eta_at(self, step: int) -> float:
        """η(step), holding the last value once the run has ended."""
        return self.eta[min(step, len(self.eta) - 1)]


def observer_ids(count: int) -> list[str]:
    return [f"obs{i}" for i in range(1, count + 1)]


def run(
    scenario: Scenario,
    policy: Policy,
    *,
    max_steps: int = 5000,
    on_step: Callable[[int, Team, StepPlan], None] | None = None,
) -> Run:
    """Run one scenario to its end; `on_step` sees each step's team and plan (do not keep
    `team.known` without copying it: the run goes on revealing cells into it)."""
    scenario.check()
    truth = scenario.truth
    observers = list(scenario.observers)
    actor, goal = scenario.actor, scenario.goal
    ids = observer_ids(len(observers))
    known = np.full(truth.shape, UNKNOWN, dtype=np.int8)
    for cell in observers:
        sense(known, truth, cell)
    if actor is not None:
        sense(known, truth, actor)  # the actor's SV is known at the start (SPEC §1)

    def where() -> dict[str, Cell]:
        robots = dict(zip(ids, observers, strict=True))
        if actor is not None:
            robots["actor"] = actor
        return robots

    eta, gamma, positions = [explored_percent(known)], [0.0], [where()]
    potential: np.ndarray | None = None
    actor_moves = 0
    step = 0
    status = MAX_STEPS
    # C, NC, MA and NMA are functions of (known map, robots' cells): once those repeat with
    # no cell revealed in between, the run would cycle forever (a deadlock or a livelock).
    recent: set[tuple[tuple[Cell, ...], Cell | None]] = {(tuple(observers), actor)}
    while True:
        if actor is not None and actor == goal:
            status = REACHED
            break
        team = Team(known, observers, actor, goal, potential)
        plan = plan_step(team, policy)
        if on_step is not None:
            on_step(step, team, plan)
        if plan.explored:
            if actor is None:
                status = EXPLORED
                break
            assert goal is not None
            if shortest_path(known, actor, goal, role="actor", method=policy.method) is None:
                status = UNREACHABLE
                break
        if step >= max_steps:
            break
        potential = plan.potential
        observers = plan.observers_next
        new = sum(sense(known, truth, cell) for cell in observers)
        if actor is not None and plan.actor_next is not None and plan.actor_next != actor:
            actor = plan.actor_next
            actor_moves += 1
        step += 1
        eta.append(explored_percent(known))
        gamma.append(redundancy_percent(step, new, len(observers)))
        positions.append(where())
        if new:
            recent.clear()
        elif policy.algorithm != "EB" and (tuple(observers), actor) in recent:
            status = STALLED
            break
        recent.add((tuple(observers), actor))
    return Run(status, step, eta, gamma, positions, known, actor_moves)
