"""Invariants of every run, over random worlds, robot counts 1–7 and every algorithm (CP and
OA too: CP must never stall, OA must never step onto a cell nobody has seen)."""

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from base.grid import FREE, frontier_mask
from base.policy import Policy
from base.scenario import Scenario
from coordinator.planning import shortest_path
from coordinator.step import StepPlan, Team
from sim.stepsim import EXPLORED, MAX_STEPS, REACHED, STALLED, UNREACHABLE, run


@st.composite
def worlds(draw):
    rows = draw(st.integers(2, 11))
    cols = draw(st.integers(2, 11))
    density = draw(st.sampled_from([0.0, 0.15, 0.3, 0.45]))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    truth = (rng.random((rows, cols)) < density).astype(np.int8)
    free = [tuple(int(v) for v in c) for c in np.argwhere(truth == FREE)]
    with_actor = draw(st.booleans()) and len(free) >= 3
    wanted = draw(st.integers(1, 7))
    count = min(wanted, len(free) - (2 if with_actor else 0))
    assume(count >= 1)
    picks = rng.permutation(len(free))
    observers = tuple(free[i] for i in picks[:count])
    actor = goal = None
    if with_actor:
        actor, goal = free[picks[count]], free[picks[count + 1]]
    policy = Policy(
        algorithm=draw(st.sampled_from(["C", "NC", "EB", "CP"])),
        alpha=draw(st.sampled_from([1.0, 30.0])),
        actor=draw(st.sampled_from(["MA", "NMA", "OA"])),
        give_way=draw(st.booleans()),
        method=draw(st.sampled_from(["auto", "heap", "bidir-scan", "astar", "csgraph"])),
    )
    return Scenario(truth, observers, actor, goal), policy


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds())
def test_robots_never_collide_jump_or_enter_unexplored_or_blocked_cells(world):
    scenario, policy = world
    truth = scenario.truth
    seen_steps = []

    def check(step: int, team: Team, plan: StepPlan) -> None:
        seen_steps.append(step)
        now = list(team.observers) + ([team.actor] if team.actor is not None else [])
        after = list(plan.observers_next)
        if team.actor is not None:
            assert plan.actor_next is not None
            after.append(plan.actor_next)
        assert len(set(now)) == len(now)
        assert len(set(after)) == len(after), "two robots would share a cell"
        for a, b in zip(now, after, strict=True):
            assert abs(a[0] - b[0]) + abs(a[1] - b[1]) <= 1, "a move is not to an adjacent cell"
            if a != b:
                assert team.known[b] == FREE, "a robot moves into an unexplored or blocked cell"
                assert truth[b] == FREE
        if team.goal is not None:
            assert team.goal not in plan.observers_next, "an observer parks on the goal"

    result = run(scenario, policy, max_steps=600, on_step=check)
    assert result.status in {EXPLORED, REACHED, UNREACHABLE, STALLED, MAX_STEPS}
    if policy.algorithm != "EB":
        assert result.status != MAX_STEPS, "C, NC and CP runs end by themselves"
    if policy.algorithm == "CP" and scenario.actor is None:
        # with an actor, bodies may corner each other for good (an observer in the actor's
        # dead end, the blind actor in the only way to the unseen cells): no rule helps there
        assert result.status != STALLED, "CP has no livelock"
    if result.status == REACHED:
        assert result.positions[-1]["actor"] == scenario.goal
    if result.status == UNREACHABLE and policy.give_way:
        route = shortest_path(truth, scenario.actor, scenario.goal, role="actor")
        if policy.algorithm == "CP" and route is not None:
            # CP ends when no observer can reach a frontier cell: then nobody will ever see
            # the way, and the blind actor cannot take it
            walls = truth.copy()
            walls[scenario.goal] = 1
            frontier = frontier_mask(result.known)
            for robot, cell in result.positions[-1].items():
                if robot != "actor":
                    assert not any(
                        shortest_path(walls, cell, tuple(f), role="actor")
                        for f in np.argwhere(frontier)
                        if tuple(f) != scenario.goal
                    ), "CP gave up on a frontier cell an observer could reach"
        else:
            assert route is None, "a goal the actor could reach was declared unreachable"
    assert len(result.eta) == result.steps + 1 == len(result.positions)
    final = result.positions[-1]
    assert len(set(final.values())) == len(final)
