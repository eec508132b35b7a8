"""The step simulator: the paper's exploration loop in one process, no clock, no physics.

Each step the coordinator's `plan_step` decides (inside `run_mission`, the loop the coordinator
process runs too), the robots move exactly to their next cells, and every observer senses its
SV from the true map.
"""

from __future__ import annotations

from collections.abc import Callable

from base.grid import Cell
from base.grid import sv_states as radar
from base.policy import Policy
from base.scenario import Scenario
from coordinator.mission import (  # noqa: F401  (the statuses are part of this module's API)
    EXPLORED,
    MAX_STEPS,
    REACHED,
    STALLED,
    UNREACHABLE,
    Outcome,
    Run,
    run_mission,
)
from coordinator.step import StepPlan, Team

ACTOR = "actor"


def observer_ids(count: int) -> list[str]:
    return [f"obs{i}" for i in range(1, count + 1)]


def run(
    scenario: Scenario,
    policy: Policy,
    *,
    max_steps: int = 5000,
    on_step: Callable[[int, Team, StepPlan], None] | None = None,
    incremental: bool = True,
) -> Run:
    """Run one scenario to its end; `on_step` sees each step's team and plan (do not keep
    `team.known` without copying it: the run goes on revealing cells into it). With
    `incremental` off, every step plans from scratch (`mission.run_mission`)."""
    scenario.check()
    truth = scenario.truth
    ids = observer_ids(len(scenario.observers))
    cells: dict[str, Cell] = dict(zip(ids, scenario.observers, strict=True))
    sensed = [s for cell in scenario.observers for s in radar(truth, cell)]
    actor = None
    if scenario.actor is not None:
        actor = ACTOR
        cells[ACTOR] = scenario.actor
        sensed += radar(truth, scenario.actor)  # the actor's SV is known at the start (SPEC §1)

    def execute(_step: int, commands: dict[str, Cell], _plan: StepPlan) -> Outcome:
        seen = [s for robot, cell in commands.items() if robot != ACTOR for s in radar(truth, cell)]
        return Outcome(dict(commands), seen)

    return run_mission(
        truth.shape,
        Outcome(cells, sensed),
        ids,
        policy,
        execute,
        actor=actor,
        goal=scenario.goal,
        max_steps=max_steps,
        on_step=on_step,
        incremental=incremental,
    )
