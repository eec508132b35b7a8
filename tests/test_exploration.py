import numpy as np
import pytest
from conftest import grid

from base.grid import frontier_mask, unknown_neighbours
from coordinator.exploration import (
    brute_moves,
    frontier_targets,
    give_way,
    observer_moves,
)
from coordinator.planning import Graph, arc_costs


def literal_c(frontier, counts, observers, shape, alpha, collaborative):
    """SPEC §4.2 steps 3–4 written out with plain loops, as an oracle."""
    norm = shape[0] ** 2 + shape[1] ** 2
    cells = [tuple(map(int, f)) for f in frontier]
    utility = {
        f: (min(int(n), 5) / 5 if collaborative else 0.0)
        for f, n in zip(cells, counts, strict=True)
    }
    cost = {
        (o, f): ((observers[o][0] - f[0]) ** 2 + (observers[o][1] - f[1]) ** 2) / norm
        for o in range(len(observers))
        for f in cells
    }
    weight = alpha if collaborative else 1.0
    targets = [None] * len(observers)
    while any(t is None for t in targets):
        best = None
        for o in range(len(observers)):
            if targets[o] is not None:
                continue
            for f in cells:
                score = utility[f] - weight * cost[o, f]
                if best is None or score > best[0]:
                    best = (score, o, f)
        _, o, f = best
        targets[o] = f
        if collaborative:
            for g in cells:
                utility[g] *= ((g[0] - f[0]) ** 2 + (g[1] - f[1]) ** 2) / norm
    return targets


@pytest.mark.parametrize("collaborative", [True, False])
def test_frontier_targets_match_the_literal_rule(collaborative):
    rng = np.random.default_rng(5)
    for _ in range(200):
        shape = (int(rng.integers(3, 15)), int(rng.integers(3, 15)))
        known = rng.choice([-1, -1, 0, 0, 1], size=shape).astype(np.int8)
        mask = frontier_mask(known)
        if not mask.any():
            continue
        frontier = np.argwhere(mask)
        counts = unknown_neighbours(known)[mask]
        observers = [tuple(int(v) for v in rng.integers(0, shape)) for _ in range(4)]
        alpha = float(rng.choice([1, 10, 30, 50]))
        got = frontier_targets(
            frontier, counts, observers, shape, alpha=alpha, collaborative=collaborative
        )
        assert got == literal_c(frontier, counts, observers, shape, alpha, collaborative)


def test_c_with_a_huge_alpha_is_nc_and_gives_everyone_a_target():
    rng = np.random.default_rng(11)
    for _ in range(50):
        known = rng.choice([-1, -1, 0, 0, 1], size=(12, 12)).astype(np.int8)
        mask = frontier_mask(known)
        if not mask.any():
            continue
        frontier, counts = np.argwhere(mask), unknown_neighbours(known)[mask]
        observers = [tuple(int(v) for v in rng.integers(0, 12, 2)) for _ in range(5)]
        huge = frontier_targets(
            frontier, counts, observers, (12, 12), alpha=1e300, collaborative=True
        )
        nc = frontier_targets(frontier, counts, observers, (12, 12), alpha=1, collaborative=False)
        assert None not in huge
        assert huge == nc


def test_c_spreads_observers_where_nc_sends_them_together():
    known = grid("""
        ?????????
        .........
        .........
        .........
        ????.????
    """)
    mask = frontier_mask(known)
    frontier, counts = np.argwhere(mask), unknown_neighbours(known)[mask]
    observers = [(2, 0), (2, 1)]
    nc = frontier_targets(frontier, counts, observers, known.shape, alpha=1, collaborative=False)
    c = frontier_targets(frontier, counts, observers, known.shape, alpha=1, collaborative=True)
    assert nc[0] == nc[1] or abs(nc[0][1] - nc[1][1]) <= 1  # both go for what is nearest
    assert abs(c[0][0] - c[1][0]) + abs(c[0][1] - c[1][1]) >= 3  # C's discount splits them


def test_a_reserved_or_occupied_next_cell_makes_the_later_observer_stay():
    known = grid("""
        ?????
        .....
        .....
    """)
    graph = Graph(arc_costs(known, "observer"))
    # both want the frontier cell (1, 1): the first reserves it, the second has no way left
    moves, paths = observer_moves(graph, [(2, 1), (1, 0)], [(1, 1), (1, 1)], [], method="heap")
    assert moves == [(1, 1), (1, 0)]
    assert paths[1] is None and graph.costs[1, 1] == 0
    # an observer's own cell stays passable while planning, but nobody moves into it
    graph = Graph(arc_costs(known, "observer"))
    moves, paths = observer_moves(graph, [(1, 0), (1, 1)], [(1, 2), (1, 4)], [], method="heap")
    assert paths[0] is not None and paths[0].next_cell == (1, 1)
    assert moves == [(1, 0), (1, 2)]
    # a next cell held by a robot planned elsewhere (the actor) is taken too
    graph = Graph(arc_costs(known, "observer"))
    moves, _ = observer_moves(graph, [(2, 1)], [(1, 1)], [(1, 1)], method="heap")
    assert moves == [(2, 1)]


def test_an_observer_with_no_path_waits():
    known = grid("""
        ..#..
        ..#..
    """)
    graph = Graph(arc_costs(known, "observer"))
    moves, paths = observer_moves(graph, [(0, 0)], [(0, 4)], [], method="bidir-heap")
    assert moves == [(0, 0)] and paths == [None]


def test_eb_moves_to_the_least_potential_and_adds_the_penalty_where_it_stood():
    known = grid("""
        ...
        .#.
        ...
    """)
    potential = np.zeros(known.shape)
    potential[0, 1] = 5.0
    moves, after = brute_moves(potential, known, [(0, 0)], [], penalty=2.0)
    assert moves == [(1, 0)]  # (0, 1) costs 5, (1, 0) costs 0
    assert after[0, 0] == 2.0 and after[0, 1] == 5.0 and np.isinf(after[1, 1])
    assert potential[0, 0] == 0.0  # the input is not changed


def test_eb_never_sends_two_observers_to_one_cell_nor_onto_robots_or_goal():
    known = grid("""
        ...
        ...
    """)
    moves, _ = brute_moves(np.zeros(known.shape), known, [(0, 0), (0, 2)], [(1, 0)], penalty=1)
    # (0, 1) is the only free choice for both: the second observer goes down instead
    assert moves == [(0, 1), (1, 2)]
    boxed = grid("""
        .#
        ##
    """)
    assert brute_moves(np.zeros(boxed.shape), boxed, [(0, 0)], [], penalty=1)[0] == [(0, 0)]


def test_give_way_steps_aside_or_leads_the_actor_out():
    known = grid("""
        .....
        ...#.
    """)
    route = [(0, 0), (0, 1), (0, 2), (0, 3), (0, 4)]
    # an idle observer on the route steps off it, into the first free side cell
    assert give_way(known, [(0, 2)], [(0, 2)], route, [(0, 0), (0, 4)]) == [(1, 2)]
    # with no side cell free it walks one cell on towards the goal, never onto it
    assert give_way(known, [(0, 3)], [(0, 3)], route, [(0, 0), (0, 4)]) == [(0, 3)]
    corridor = grid(".....")
    assert give_way(corridor, [(0, 2)], [(0, 2)], route, [(0, 0), (0, 4)]) == [(0, 3)]
    # an observer already moving is left alone
    assert give_way(known, [(0, 2)], [(0, 1)], route, [(0, 0), (0, 4)]) == [(0, 1)]
