"""The planning state kept between steps (issue 18): equal to what a step computes afresh,
and guides that keep every search exact on the maps that come after them."""

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_planning import oracle

import coordinator.incremental as incremental
import coordinator.mission as mission
import coordinator.planning as planning
from base.grid import FREE, OBSTACLE, UNKNOWN, frontier_mask, sense, unknown_neighbours
from base.mapfile import read_map
from base.policy import Policy
from base.scenario import Scenario
from coordinator.exploration import aim
from coordinator.incremental import PlanState
from coordinator.planning import (
    FRONTIER_ARC,
    NO_WAY,
    arc_costs,
    reversed_field,
    reversed_weights,
    search,
)
from seeingeye.commands.bench_scale import starts
from seeingeye.paths import MAPS
from sim.stepsim import run
from sim.worlds import tiled


def world(seed: int, shape=(18, 23)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.where(rng.random(shape) < 0.3, OBSTACLE, FREE).astype(np.int8)


def afresh(state: PlanState, known: np.ndarray) -> None:
    """Every part of the state against its from-scratch computation."""
    costs = arc_costs(known, "observer")
    assert np.array_equal(state.unknown, unknown_neighbours(known))
    assert np.array_equal(state.costs, costs)
    assert np.array_equal(state.frontier(), np.argwhere(frontier_mask(known)))
    assert state.graph().flat == np.pad(costs, 1).ravel().tolist()
    hopeful = np.where(known == UNKNOWN, FRONTIER_ARC, costs)
    assert np.array_equal(state._weights, reversed_weights(hopeful))


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.lists(st.integers(0, 18 * 23 - 1), min_size=1, max_size=30))
def test_the_kept_state_is_the_state_computed_afresh_after_any_changes(seed, places):
    """Cells seen a few at a time, a robot's graph blocking cells in between, and now and
    then a known cell changed the other way (a wreck made an obstacle, then freed)."""
    truth = world(seed)
    known = np.full(truth.shape, UNKNOWN, dtype=np.int8)
    state = PlanState()
    rng = np.random.default_rng(seed)
    for i, place in enumerate(places):
        cell = divmod(place, truth.shape[1])
        sense(known, truth, cell)
        if i % 7 == 3:
            known[cell] = OBSTACLE if known[cell] == FREE else FREE
        state.update(known)
        afresh(state, known)
        graph = state.graph()
        for _ in range(3):  # the next update takes these back
            graph.block((int(rng.integers(truth.shape[0])), int(rng.integers(truth.shape[1]))))
    state.update(known)
    afresh(state, known)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 6))
def test_a_guide_made_on_an_earlier_map_keeps_later_searches_exact(seed, later):
    """A guide made while much was unknown, then more seen and cells reserved: the guided
    search still finds a shortest path (networkx's length on today's graph)."""
    saved = planning.GUIDED_CELLS, planning.GUIDE_BUDGET, planning.BIDIR_SLACK
    # guides on any map, and unguided searches that give up at once and make one (a zero
    # budget factor leaves guided searches unbounded)
    planning.GUIDED_CELLS, planning.GUIDE_BUDGET, planning.BIDIR_SLACK = 0, 0, 2
    try:
        guided(seed, later)
    finally:
        planning.GUIDED_CELLS, planning.GUIDE_BUDGET, planning.BIDIR_SLACK = saved


def guided(seed: int, later: int) -> None:
    truth = world(seed)
    rng = np.random.default_rng(seed)
    free = np.argwhere(truth == FREE)
    start, goal = (tuple(int(v) for v in free[i]) for i in rng.choice(len(free), 2, replace=False))
    known = np.full(truth.shape, UNKNOWN, dtype=np.int8)
    for cell in (start, goal, *map(tuple, free[rng.choice(len(free), 40)])):
        sense(known, truth, cell)
    state = PlanState()
    state.update(known)
    made = state.guide(0, start, goal, make=True)
    for _ in range(later):  # more is seen: costs only rise where the guide was made
        for cell in free[rng.choice(len(free), 15)]:
            sense(known, truth, tuple(cell))
        state.update(known)
        assert state.guide(0, start, goal, make=False) is made  # kept, not made again
        graph = state.graph()
        blocked = [tuple(int(v) for v in free[i]) for i in rng.choice(len(free), 3)]
        for cell in blocked:
            if cell not in (start, goal):
                graph.block(cell)
        reference = oracle(known, "observer")
        reference.remove_nodes_from(c for c in blocked if c not in (start, goal))
        # robot 0 on its old guide; robot 1 has none: unguided, over budget, then its own
        for who in (0, 1):
            found = search(graph, start, goal, who=who)
            try:
                length = nx.shortest_path_length(reference, start, goal, weight="weight")
            except (nx.NetworkXNoPath, nx.NodeNotFound):
                assert found is None
                continue
            assert found is not None and found.cost == pytest.approx(length)
            assert found.cells[0] == start and found.cells[-1] == goal
            for a, b in zip(found.cells, found.cells[1:], strict=False):
                assert reference.has_edge(a, b)


def hopeful_oracle(known: np.ndarray) -> nx.DiGraph:
    """The guides' graph from the module's words: every cell not an obstacle, unknown ones
    taken as frontier cells; entering a frontier cell costs 0.3, an interior one 1."""
    rows, cols = known.shape
    frontier = frontier_mask(known)
    graph = nx.DiGraph()
    for r in range(rows):
        for c in range(cols):
            if known[r, c] == OBSTACLE:
                continue
            graph.add_node((r, c))
            for a, b in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
                if 0 <= a < rows and 0 <= b < cols and known[a, b] != OBSTACLE:
                    cheap = known[a, b] == UNKNOWN or frontier[a, b]
                    graph.add_edge((r, c), (a, b), weight=0.3 if cheap else 1.0)
    return graph


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([0.25, 0.5, 1.0]))
def test_a_guide_holds_every_cells_cost_to_its_goal_up_to_its_cap(seed, share):
    """A guide's field against networkx's distances to the goal: the cost of every cell
    within the cap (those exactly at it too), the cap for the rest; once it holds every
    cell that can reach the goal, the others read `NO_WAY`."""
    truth = world(seed)
    rng = np.random.default_rng(seed)
    known = np.where(rng.random(truth.shape) < 0.3, UNKNOWN, truth).astype(np.int8)
    free = np.argwhere(known == FREE)
    if len(free) == 0:
        return
    goal = tuple(int(v) for v in free[rng.integers(len(free))])
    far = nx.single_source_dijkstra_path_length(hopeful_oracle(known).reverse(), goal)
    tenths = {cell: round(10 * d) for cell, d in far.items()}
    cap = sorted(tenths.values())[int(share * (len(tenths) - 1))]  # some cells right at it
    hopeful = np.where(known == UNKNOWN, FRONTIER_ARC, arc_costs(known, "observer"))
    guide = reversed_field(reversed_weights(hopeful), known.shape, goal, cap)
    rows, cols = known.shape
    index = {(r, c): (r + 1) * (cols + 2) + c + 1 for r in range(rows) for c in range(cols)}
    for cell, at in index.items():
        cost = tenths.get(cell)
        if cost is not None and cost <= cap:
            assert guide.costs[at] == cost and guide.reached(at), cell
        else:
            assert guide.costs[at] == cap and not guide.reached(at), cell
    assert guide.cells == sum(cost <= cap for cost in tenths.values())
    if share == 1.0:  # it reached all there is
        closed = guide.closed()
        for cell, at in index.items():
            assert closed.costs[at] == tenths.get(cell, NO_WAY), cell
            assert closed.reached(at) == (cell in tenths)


def test_a_known_cell_that_changes_drops_the_guides():
    """A wreck's cell freed again lowers a cost: a guide made before could overestimate."""
    truth = world(3)
    known = truth.copy()
    free = [tuple(int(v) for v in c) for c in np.argwhere(truth == FREE)]
    state = PlanState()
    state.update(known)
    assert state.guide(0, free[0], free[-1], make=True) is not None
    known[free[5]] = OBSTACLE
    state.update(known)
    assert state.guide(0, free[0], free[-1], make=False) is None


def test_with_the_state_a_mission_is_the_same_to_the_step(monkeypatch):
    """On a map below `GUIDED_CELLS` the state changes nothing but the time: the same
    robots in the same cells at every step as a mission planned from scratch (the state
    kept here on a map smaller than a mission loop keeps it on)."""
    monkeypatch.setattr(mission, "INCREMENTAL_CELLS", 0)
    truth = tiled(read_map(MAPS / "navlab.txt"), 60, 60)
    scenario = Scenario(truth, starts(truth, 8), None, None)
    policy = Policy("C", 30.0, escape=True)
    kept = run(scenario, policy, max_steps=300)
    fresh = run(scenario, policy, max_steps=300, incremental=False)
    assert kept.status == fresh.status and kept.steps == fresh.steps > 100
    assert kept.positions == fresh.positions


def test_a_robot_walking_on_to_its_goal_reads_its_last_path_without_a_search(monkeypatch):
    """The rest of the last guided path is the answer while it is still a shortest one
    (no search at all); a cell of it blocked, or made dearer by what was seen while another
    way stays as cheap, and the robot searches again, and finds the shorter way."""
    monkeypatch.setattr(planning, "GUIDED_CELLS", 0)
    monkeypatch.setattr(planning, "GUIDE_US", 0.0)  # a guide for every search
    searched = []
    real = planning._guided
    monkeypatch.setattr(planning, "_guided", lambda *a: searched.append(a[1]) or real(*a))
    # two ways east along rows 1 and 3 of an open floor; row 2 a wall between them
    known = np.full((5, 12), FREE, dtype=np.int8)
    known[2, 1:11] = OBSTACLE
    known[0, :] = known[4, :] = UNKNOWN  # rows 1 and 3 are frontier cells (0.3 to enter)
    state = PlanState()
    state.update(known)
    start, goal = (1, 0), (1, 11)
    first = search(state.graph(), start, goal, who=0)
    assert first is not None and searched == [start]
    assert [r for r, _ in first.cells[1:-1]] == [1] * 10  # straight along row 1
    for here in first.cells[1:4]:  # walking on, nothing changed: no search
        state.update(known)
        again = search(state.graph(), here, goal, who=0)
        assert again is not None and again.cells == first.cells[first.cells.index(here) :]
    assert searched == [start]
    graph = state.graph()
    graph.block((1, 8))  # a reservation on the way: searched again, around it
    around = search(graph, (1, 3), goal, who=0)
    assert searched == [start, (1, 3)] and around is not None and (1, 8) not in around.cells
    known[0, 5:] = FREE  # row 1 no frontier from column 4 on: dearer, while row 3 is not
    state.update(known)
    searched.clear()
    dearer = search(state.graph(), (1, 3), goal, who=0)
    assert searched == [(1, 3)] and dearer is not None
    reference = oracle(known, "observer")
    assert dearer.cost == pytest.approx(
        nx.shortest_path_length(reference, (1, 3), goal, weight="weight")
    )


def test_robots_sharing_a_goal_share_its_field_and_a_peer_makes_the_same_one(monkeypatch):
    """Three observers head for one goal: one field is made for all (it reaches the
    farthest), and an auction's peer, knowing the targets but planning only its own robot,
    makes that same field and finds that same path."""
    monkeypatch.setattr(planning, "GUIDED_CELLS", 0)
    monkeypatch.setattr(planning, "GUIDE_US", 0.0)  # a guide for every search
    made = []
    real = planning.reversed_field
    monkeypatch.setattr(incremental, "reversed_field", lambda *a: made.append(a[3]) or real(*a))
    rng = np.random.default_rng(11)
    known = np.where(rng.random((30, 40)) < 0.15, OBSTACLE, FREE).astype(np.int8)
    known[0:8, 20:32] = UNKNOWN  # a part unseen: the guides' graph takes it as frontier
    observers, goal = [(0, 0), (29, 0), (15, 2)], (15, 39)
    known[tuple(np.transpose([*observers, goal]))] = FREE
    targets: list = [goal] * 3
    coordinator, peer = PlanState(), PlanState()
    coordinator.update(known)
    graph = coordinator.graph()
    graph.guides.aim(observers, targets)
    everyone = [search(graph, cell, goal, who=who) for who, cell in enumerate(observers)]
    assert all(path is not None for path in everyone)
    assert len(made) == 1  # one field, the farthest observer's reach
    for who in range(3):
        peer.update(known)
        mine = peer.graph()
        mine.guides.aim(observers, targets)
        alone = search(mine, observers[who], goal, who=who)
        assert alone == everyone[who]
        ours = coordinator.guide(who, observers[who], goal, make=False)
        theirs = peer.guide(who, observers[who], goal, make=False)
        assert np.array_equal(np.asarray(ours.costs), np.asarray(theirs.costs))
        peer = PlanState()


def test_a_path_planned_again_around_a_reservation_is_the_one_read_next_step(monkeypatch):
    """A robot moves along the path it planned around this step's reservation, so that
    path, not its first one, is the last path its next search reads: a sidestep on an open
    floor, then no search at all while the rest of it is still a shortest one."""
    monkeypatch.setattr(planning, "GUIDED_CELLS", 0)
    monkeypatch.setattr(planning, "GUIDE_US", 0.0)  # a guide for every search
    searched = []
    real = planning._guided
    monkeypatch.setattr(planning, "_guided", lambda *a: searched.append(a[1]) or real(*a))
    known = np.full((5, 9), FREE, dtype=np.int8)  # all seen: every cell 1 to enter
    state = PlanState()
    state.update(known)
    start, goal = (2, 0), (2, 8)
    graph = state.graph()
    first = search(graph, start, goal, who=0)
    assert first is not None and first.cost == 8.0
    graph.block(first.cells[1])  # another robot reserved the first cell of the way
    around = search(graph, start, goal, who=0, keep=True)
    assert around is not None and around.cost == 10.0 and first.cells[1] not in around.cells
    step = around.cells[1]  # the sidestep the robot makes
    searched.clear()
    state.update(known)
    walking = search(state.graph(), step, goal, who=0)
    assert searched == [] and walking is not None and walking.cells == around.cells[1:]


def test_robots_new_to_a_goal_read_their_paths_from_one_search_from_it(monkeypatch):
    """On a map with guides, a goal that several robots are new to this step (their target
    changed) is searched once, from the goal, and every robot heading there reads its path
    from that search (networkx's lengths); the next step, the same targets kept, they read
    their kept paths or search on guides as before."""
    monkeypatch.setattr(planning, "GUIDED_CELLS", 0)
    rng = np.random.default_rng(5)
    known = np.where(rng.random((30, 40)) < 0.15, OBSTACLE, FREE).astype(np.int8)
    known[0:8, 20:32] = UNKNOWN
    observers, goal = [(0, 0), (29, 0), (15, 2), (10, 5)], (15, 39)
    known[tuple(np.transpose([*observers, goal]))] = FREE
    reference = oracle(known, "observer")
    targets: list = [goal] * len(observers)
    state = PlanState()
    state.update(known)
    searches = []
    real = planning.dijkstra
    monkeypatch.setattr(planning, "dijkstra", lambda *a, **k: searches.append(1) or real(*a, **k))
    graph = state.graph()
    aim(graph, observers, targets)
    assert graph.shares(goal)
    for who, cell in enumerate(observers):
        path = search(graph, cell, goal, who=who)
        try:
            want = nx.shortest_path_length(reference, cell, goal, weight="weight")
        except nx.NetworkXNoPath:
            assert path is None
            continue
        assert path is not None and path.cost == pytest.approx(want)
    assert len(searches) == 1  # one scipy search, from the goal: no guide was made
    state.update(known)
    again = state.graph()
    aim(again, observers, targets)  # the same targets: nobody is new to the goal
    assert not again.shares(goal)
