import networkx as nx
import numpy as np
import pytest
from conftest import grid

from base.grid import FREE
from coordinator.planning import (
    FRONTIER_ARC,
    INTERIOR_ARC,
    METHODS,
    Graph,
    arc_costs,
    choose_method,
    search,
    shortest_path,
)


def oracle(known: np.ndarray, role: str) -> nx.DiGraph:
    """The same directed graph, built independently from SPEC §4.4's words."""
    rows, cols = known.shape
    graph = nx.DiGraph()
    for r in range(rows):
        for c in range(cols):
            if known[r, c] != FREE:
                continue
            graph.add_node((r, c))
            for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                a, b = r + dr, c + dc
                if not (0 <= a < rows and 0 <= b < cols) or known[a, b] != FREE:
                    continue
                block = known[max(a - 1, 0) : a + 2, max(b - 1, 0) : b + 2]
                frontier = (block == -1).any()
                weight = 0.3 if role == "observer" and frontier else 1.0
                graph.add_edge((r, c), (a, b), weight=weight)
    return graph


def check_path(known, path, start, goal):
    assert path.cells[0] == start and path.cells[-1] == goal
    for a, b in zip(path.cells, path.cells[1:], strict=False):
        assert abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1
    assert all(known[c] == FREE for c in path.cells)


@pytest.mark.parametrize("role", ["observer", "actor"])
def test_every_method_matches_the_networkx_oracle_on_random_maps(role):
    rng = np.random.default_rng(2024)
    checked = 0
    for _ in range(120):
        rows, cols = (int(x) for x in rng.integers(1, 14, 2))
        known = rng.choice([-1, 0, 0, 0, 1], size=(rows, cols)).astype(np.int8)
        reference = oracle(known, role)
        free = [tuple(int(v) for v in c) for c in np.argwhere(known == FREE)]
        if not free:
            continue
        for _ in range(4):
            start = free[rng.integers(len(free))]
            goal = free[rng.integers(len(free))]
            try:
                want = nx.dijkstra_path_length(reference, start, goal)
            except nx.NetworkXNoPath:
                want = None
            for method in METHODS:
                path = shortest_path(known, start, goal, role=role, method=method)
                if want is None:
                    assert path is None, (method, start, goal)
                    continue
                assert path is not None, (method, start, goal)
                assert path.cost == pytest.approx(want, abs=1e-9), (method, start, goal)
                check_path(known, path, start, goal)
                recomputed = sum(
                    reference.edges[a, b]["weight"]
                    for a, b in zip(path.cells, path.cells[1:], strict=False)
                )
                assert recomputed == pytest.approx(path.cost, abs=1e-9)
            checked += 1
    assert checked > 300


def test_observer_costs_are_directed_and_bidirectional_searches_respect_it():
    known = grid("""
        .....
        .....
        ????.
    """)
    # entering the frontier row 2 costs 0.3, entering row 1 from row 2 costs 1 per cell
    there = shortest_path(known, (0, 0), (1, 0), role="observer", method="bidir-heap")
    back = shortest_path(known, (1, 0), (0, 0), role="observer", method="bidir-heap")
    assert there is not None and back is not None
    assert there.cost == pytest.approx(0.3)
    assert back.cost == pytest.approx(1.0)
    for method in METHODS:
        assert shortest_path(known, (0, 0), (1, 4), method=method).cost == pytest.approx(1.5)
        assert shortest_path(known, (1, 4), (0, 0), method=method).cost == pytest.approx(2.2)


def test_observer_paths_hug_the_frontier():
    known = grid("""
        ?????
        .....
        .....
        .....
    """)
    path = shortest_path(known, (2, 0), (2, 4), role="observer", method="heap")
    assert path is not None
    # going up to the frontier row and along it (0.3 a cell) beats the straight line
    assert path.cost == pytest.approx(0.3 + 0.3 * 4 + 1.0)
    straight = shortest_path(known, (2, 0), (2, 4), role="actor", method="heap")
    assert straight is not None and straight.cost == 4.0


def test_no_path_start_or_goal_not_free_and_trivial_paths():
    known = grid("""
        ..#..
        ..#..
    """)
    for method in METHODS:
        assert shortest_path(known, (0, 0), (0, 4), method=method) is None
        assert shortest_path(known, (0, 0), (0, 2), method=method) is None
        path = shortest_path(known, (1, 1), (1, 1), method=method)
        assert path is not None and path.cells == [(1, 1)] and path.cost == 0.0
        assert path.next_cell == (1, 1)


def test_bad_arguments_raise_value_errors():
    known = grid("...")
    with pytest.raises(ValueError, match="outside"):
        shortest_path(known, (0, 0), (3, 3))
    with pytest.raises(ValueError, match="unknown method"):
        shortest_path(known, (0, 0), (0, 2), method="bfs")
    with pytest.raises(ValueError, match="role"):
        shortest_path(known, (0, 0), (0, 2), role="pilot")  # type: ignore[arg-type]


def test_arc_costs_are_tenths_into_frontier_and_interior_cells():
    known = grid("""
        ?..
        ...
        ..#
    """)
    costs = arc_costs(known, "observer")
    assert costs.tolist() == [
        [0, FRONTIER_ARC, INTERIOR_ARC],
        [FRONTIER_ARC, FRONTIER_ARC, INTERIOR_ARC],
        [INTERIOR_ARC, INTERIOR_ARC, 0],
    ]
    assert (arc_costs(known, "actor") == np.where(known == FREE, INTERIOR_ARC, 0)).all()


def test_a_blocked_cell_leaves_the_graph_for_every_form():
    known = grid("""
        ...
        .#.
        ...
    """)
    graph = Graph(arc_costs(known, "actor"))
    for method in METHODS:  # builds the flat list and the matrix before the block
        assert search(graph, (0, 0), (0, 2), method=method).cost == 2.0
    graph.block((0, 1))
    for method in METHODS:
        path = search(graph, (0, 0), (0, 2), method=method)
        assert path is not None and (0, 1) not in path.cells and path.cost == 6.0


def test_auto_prefers_search_for_near_goals_and_scipy_for_far_ones_on_big_maps():
    assert choose_method(540, (0, 0), (5, 5)) == "bidir-heap"
    assert choose_method(540, (0, 0), (19, 26)) == "csgraph"
    assert choose_method(1_000_000, (0, 0), (30, 30)) == "bidir-heap"
    assert choose_method(1_000_000, (0, 0), (999, 999)) == "csgraph"
    assert choose_method(10_000, (0, 0), (99, 99)) == "csgraph"


def test_the_policy_names_every_planner_and_auto():
    from base.policy import METHODS
    from coordinator.planning import PLANNERS

    assert (*PLANNERS, "auto") == METHODS


def test_robots_heading_for_one_goal_read_their_paths_from_one_search(monkeypatch):
    """`Graph.aim`: robots sharing a goal read shortest paths (networkx's lengths) from one
    scipy search from the goal, until a cell is blocked; after that each searches again."""
    import coordinator.planning as planning

    calls = []
    real = planning.dijkstra
    monkeypatch.setattr(
        planning, "dijkstra", lambda *a, **k: calls.append(k.get("indices")) or real(*a, **k)
    )
    rng = np.random.default_rng(7)
    known = rng.choice([-1, 0, 0, 0, 0, 1], size=(30, 30)).astype(np.int8)
    reference = oracle(known, "observer")
    component = max(nx.weakly_connected_components(reference), key=len)
    cells = sorted(component)
    goal = cells[len(cells) // 2]
    starts = [cells[int(i)] for i in rng.choice(len(cells), 6, replace=False) if cells[i] != goal]
    graph = Graph(arc_costs(known, "observer"))
    graph.aim(starts, [goal] * len(starts))
    assert graph.shares(goal)
    for start in starts:
        path = search(graph, start, goal)
        assert path is not None and path.cost == pytest.approx(
            nx.dijkstra_path_length(reference, start, goal)
        )
        check_path(known, path, start, goal)
    assert len(calls) == 1  # one search, from the goal
    # a reservation on the first robot's way: the tree is stale, the path goes round it
    first = search(graph, starts[0], goal)
    assert first is not None and len(first.cells) > 2
    blocked = first.cells[1]
    graph.block(blocked)
    assert not graph.shares(goal)
    reference.remove_node(blocked)
    again = search(graph, starts[0], goal, method="csgraph")
    try:
        want = nx.dijkstra_path_length(reference, starts[0], goal)
    except nx.NetworkXNoPath:
        assert again is None
    else:
        assert again is not None and again.cost == pytest.approx(want)
        assert blocked not in again.cells
    assert len(calls) == 2
