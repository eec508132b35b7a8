"""CP, our exploration: the leader rule, the commitment, and no livelock on arenas we did not
draw (generated, with the paper's protocol starts)."""

import numpy as np
import pytest

from base.grid import FREE, OBSTACLE, UNKNOWN
from base.policy import Policy
from base.scenario import Scenario
from coordinator.actor import optimistic_move, optimistic_route
from coordinator.cp import Commitment, clusters, cp_moves, cp_targets, path_costs
from coordinator.planning import Graph, arc_costs
from sim.arenas import FAMILIES, generate
from sim.experiments import GOAL, actor_starts, exploration_starts
from sim.stepsim import EXPLORED, REACHED, STALLED, run


def corridor() -> np.ndarray:
    """A 1-wide corridor ⟨2, 2⟩ … ⟨2, 6⟩, unknown at both ends: (1, 1) and (1, 5) are frontier."""
    known = np.full((3, 7), OBSTACLE, dtype=np.int8)
    known[1, 1:6] = FREE
    known[1, 0] = known[1, 6] = UNKNOWN
    return known


def own_costs(graph, observers, targets):
    costs = path_costs(graph, observers)
    return [np.inf if t is None else costs[o][t] for o, t in enumerate(targets)]


def test_observers_head_on_in_a_corridor_swap_targets_and_both_move():
    known = corridor()
    graph = Graph(arc_costs(known, "observer"))
    observers = [(1, 2), (1, 3)]
    head_on = [(1, 5), (1, 1)]  # each must pass the other: without the rule both would stay
    keys = own_costs(graph, observers, head_on)
    targets, moves, _ = cp_moves(graph, observers, head_on, keys, [], method="heap")
    assert targets == [(1, 1), (1, 5)]
    assert moves == [(1, 1), (1, 4)]


def test_the_leader_moves_even_when_its_only_way_holds_another_observer():
    known = corridor()
    graph = Graph(arc_costs(known, "observer"))
    observers = [(1, 3), (1, 2)]  # obs1 targets the far left, obs2 sits in its way and idles
    targets = [(1, 1), None]
    keys = own_costs(graph, observers, targets)
    got, moves, _ = cp_moves(graph, observers, targets, keys, [], method="heap")
    assert got == [None, (1, 1)] and moves == [(1, 3), (1, 1)]


def test_targets_stand_while_nothing_new_is_seen_and_are_chosen_again_after():
    known = np.full((5, 9), FREE, dtype=np.int8)
    known[:, 0] = known[:, 8] = UNKNOWN
    graph = Graph(arc_costs(known, "observer"))
    frontier = np.zeros(known.shape, dtype=bool)
    frontier[:, 1] = frontier[:, 7] = True
    observers = [(2, 2)]
    fresh, _ = cp_targets(graph, known, frontier, observers, None)
    assert fresh == [(2, 1)]  # the near side
    unknown = int(np.count_nonzero(known == UNKNOWN))
    far = Commitment(((2, 7),), unknown)
    assert cp_targets(graph, known, frontier, observers, far)[0] == [(2, 7)]
    seen_since = Commitment(((2, 7),), unknown + 3)
    assert cp_targets(graph, known, frontier, observers, seen_since)[0] == [(2, 1)]


def test_a_frontier_seen_across_a_wall_ends_cps_exploration_but_stalls_c():
    truth = np.array([[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0]], dtype=np.int8)
    scenario = Scenario(truth, ((0, 0),))  # walled in; it sees ⟨2, 2⟩, whose side it cannot reach
    assert run(scenario, Policy(algorithm="C")).status == STALLED
    cp = run(scenario, Policy(algorithm="CP"))
    assert (cp.status, cp.steps) == (EXPLORED, 0)


@pytest.mark.parametrize("family", FAMILIES)
def test_cp_explores_generated_arenas_from_the_papers_starts_without_a_stall(family):
    for seed in (7,):
        truth = generate(family, seed)
        for n in (1, 3):
            for starts in exploration_starts(n)[:2]:
                result = run(Scenario(truth, starts), Policy(algorithm="CP"), max_steps=3000)
                assert result.status == EXPLORED, (family, seed, n, starts)


@pytest.mark.parametrize("family", FAMILIES)
def test_the_actor_reaches_the_goal_with_cp_and_oa_on_generated_arenas(family):
    truth = generate(family, 9)
    for n in (1, 2, 4):
        starts, actor = actor_starts(n)[n]
        scenario = Scenario(truth, starts, actor=actor, goal=GOAL)
        result = run(scenario, Policy(algorithm="CP", actor="OA"), max_steps=3000)
        assert result.status == REACHED, (family, n)


def dead_end() -> np.ndarray:
    """A corridor ⟨2, 2⟩ … ⟨2, 5⟩ one cell wide, the goal at its closed end (1, 1), opening
    onto a room whose far side is unknown: the room's column 7 is frontier."""
    known = np.full((3, 9), OBSTACLE, dtype=np.int8)
    known[1, 1:5] = FREE
    known[:, 5:8] = FREE
    known[:, 8] = UNKNOWN
    return known


def test_an_actor_that_shuts_an_observer_in_a_dead_end_backs_out_until_it_can_leave():
    """The observer went in to see the goal; the actor came in after it. The actor's way is
    held and the observer can reach no frontier past it: the actor backs out, first to the
    corridor's mouth (1, 5), where it still shuts the observer in, then off the corridor's
    line, and waits there (before, it waited in the corridor and the two never moved)."""
    known, goal, observers = dead_end(), (1, 1), [(1, 3)]
    route = optimistic_route(known, (1, 4), goal, method="heap")
    _, _, step = optimistic_move(known, (1, 4), goal, observers, observers, route, method="heap")
    assert step == (1, 5)
    route = optimistic_route(known, (1, 5), goal, method="heap")
    _, _, step = optimistic_move(known, (1, 5), goal, observers, observers, route, method="heap")
    assert step in ((0, 5), (2, 5))
    route = optimistic_route(known, step, goal, method="heap")
    _, _, again = optimistic_move(known, step, goal, observers, observers, route, method="heap")
    assert again == step  # (1, 5) would shut the observer in again: it waits


def test_with_a_route_to_scout_the_cells_that_see_its_unknown_cells_are_clusters_of_their_own():
    """A frontier row of eight cells is one cluster; with the route's unknown cell (0, 6)
    to scout, the cells that see it, (1, 5) … (1, 7), are cut apart: an observer's target
    in that cluster (its nearest cell of it) sees what the actor needs."""
    candidates = np.zeros((3, 9), dtype=bool)
    candidates[1, 0:8] = True
    assert [len(g) for g in clusters(candidates)] == [8]
    scout = np.zeros((3, 9))
    scout[0, 6] = 1.0
    groups = clusters(candidates, scout)
    assert sorted(tuple(map(tuple, g)) for g in groups) == [
        ((1, 0), (1, 1), (1, 2), (1, 3), (1, 4)),
        ((1, 5), (1, 6), (1, 7)),
    ]


def test_no_actor_start_stalls_on_strip_arenas_where_the_goal_ends_a_corridor():
    """Strip arenas 9 and 10 (never tuned on): before the actor let observers out of dead
    ends (and the seers' clusters, and unknown cells costing two on its route), 3 and 8 of
    their ten one-observer starts stalled."""
    for seed in (9, 10):
        truth = generate("strips", seed)
        for n in (1, 2):
            for starts, actor in actor_starts(n)[:10]:
                scenario = Scenario(truth, starts, actor=actor, goal=GOAL)
                result = run(scenario, Policy(algorithm="CP", actor="OA"), max_steps=3000)
                assert result.status == REACHED, (seed, n, starts)
