"""CP's coverage tours: viewpoints that see every unknown cell, tours that visit each once and
keep their first, and the sweep they make on an open floor against the counting bound."""

import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from base.grid import FREE, OBSTACLE, UNKNOWN
from base.policy import Policy
from base.scenario import Scenario
from coordinator.cp import Row, cp_moves, seeing_path
from coordinator.planning import Graph, search
from coordinator.tours import DETOUR, Tour, _two_opt, lattice, split, tour_targets, viewpoints
from sim.stepsim import EXPLORED, run


def test_the_lattice_is_three_cells_apart_and_sees_every_line():
    assert lattice(20) == [1, 4, 7, 10, 13, 16, 19]
    assert lattice(22) == [1, 4, 7, 10, 13, 16, 19, 21]  # 19 sees up to 20: 21 needs its own
    assert lattice(2) == [1] and lattice(1) == [0]
    for size in range(1, 40):
        seen = {line + d for line in lattice(size) for d in (-1, 0, 1)}
        assert set(range(size)) <= seen, size


@settings(max_examples=60, deadline=None)
@given(st.integers(4, 14), st.integers(4, 14), st.integers(0, 2**32 - 1))
def test_viewpoints_see_every_unknown_cell_a_standing_cell_sees(rows, cols, seed):
    rng = np.random.default_rng(seed)
    known = rng.choice([FREE, OBSTACLE, UNKNOWN], size=(rows, cols), p=[0.3, 0.2, 0.5])
    standing = (known != OBSTACLE) & (rng.random((rows, cols)) < 0.8)
    points = viewpoints(known.astype(np.int8), standing)
    assert all(standing[tuple(p)] for p in points)
    seen = np.zeros((rows, cols), dtype=bool)
    for r, c in points:
        seen[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2] = True
    for r, c in np.argwhere(known == UNKNOWN):
        near = standing[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2].any()
        assert seen[r, c] or not near, (r, c)


def test_an_unknown_open_floor_gets_the_lattice_and_no_more():
    known = np.full((20, 27), UNKNOWN, dtype=np.int8)
    points = viewpoints(known, np.ones(known.shape, dtype=bool))
    assert len(points) == 7 * 9  # ⌈20 / 3⌉ × ⌈27 / 3⌉: none fewer can see 540 cells


def _length(start, between, tour):
    if not tour:
        return 0.0
    return start[tour[0]] + sum(between[a, b] for a, b in itertools.pairwise(tour))


def _line(points):
    """Viewpoints on a line: the costs between them and from an observer at 0."""
    x = np.asarray(points, dtype=float)
    return np.abs(x[:, None] - x[None, :])


def test_one_observer_on_a_line_sweeps_it_in_order():
    x = [5, 1, 9, 3, 7]
    between = _line(x)
    start = np.abs(np.asarray(x, dtype=float))[None, :]
    (tour,) = split(start, between, [None])
    assert [x[v] for v in tour] == [1, 3, 5, 7, 9]


def test_two_observers_share_a_line_so_the_longer_tour_is_short():
    x = [-6, -4, -2, 2, 4, 6]
    between = _line(x)
    start = np.array([np.abs(np.asarray(x) - 0.0), np.abs(np.asarray(x) - 0.5)])
    tours = split(start, between, [None, None])
    assert sorted(v for t in tours for v in t) == list(range(len(x)))
    longest = max(_length(start[o], between, t) for o, t in enumerate(tours))
    assert longest <= 6.5  # one goes left, one right; either alone would walk 18


def test_a_kept_first_viewpoint_stays_first_and_the_unreachable_are_left_out():
    x = [1, 2, 3, 8]
    between = _line(x)
    start = np.abs(np.asarray(x, dtype=float))[None, :].copy()
    start[0, 3] = math.inf  # the observer cannot reach 8 (and so nothing behind it)
    between[3, :] = between[:, 3] = math.inf
    between[3, 3] = 0
    (tour,) = split(start, between, [2])
    assert tour[0] == 2 and sorted(tour) == [0, 1, 2]


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 20), st.integers(0, 20)), min_size=3, max_size=9))
def test_two_opt_keeps_the_viewpoints_and_never_lengthens_a_tour(points):
    p = np.asarray(points, dtype=float)
    between = np.abs(p[:, None, :] - p[None, :, :]).sum(axis=2)
    start = np.abs(p).sum(axis=1)
    tour = list(range(len(points)))
    better = _two_opt(start, between, tour, 0)
    assert sorted(better) == tour
    assert _length(start, between, better) <= _length(start, between, tour) + 1e-9
    kept = _two_opt(start, between, tour, 1)
    assert kept[0] == 0


def test_one_observer_sweeps_an_open_floor_near_the_counting_bound():
    """With a 3 × 3 radar each move sees at most 3 new cells: ⌈(540 − 9) / 3⌉ = 177 steps at
    least. Lanes three cells apart come within 10 %; the paper's rules take over twice that
    (NC 445, C α = 30 488 steps, measured)."""
    truth = np.zeros((20, 27), dtype=np.int8)
    result = run(Scenario(truth, ((3, 1),)), Policy(algorithm="CP", method="bidir-heap"))
    bound = math.ceil((truth.size - 9) / 3)
    assert result.status == EXPLORED
    assert result.steps <= 1.1 * bound, result.steps


def test_on_floor_partly_seen_the_cover_takes_one_cell_where_the_lattice_would_take_two():
    """Two unknown cells left, each in the SV of a different lattice cell ((1, 1) and (4, 4)):
    lanes are for virgin floor (LANE), and one cell sees both."""
    known = np.full((5, 5), FREE, dtype=np.int8)
    known[2, 2] = known[3, 3] = UNKNOWN
    points = viewpoints(known, np.ones(known.shape, dtype=bool))
    assert [tuple(p) for p in points] == [(2, 2)]


def _two_points(to_far: float) -> tuple[list[Row], Tour]:
    """An observer at (0, 5) between viewpoints (0, 0) and (0, 10); its way to the far one."""
    points = np.array([[0, 0], [0, 10]])
    tour = Tour(Graph(np.ones((1, 11))), points, np.array([[0.0, 10.0], [10.0, 0.0]]))
    row = Row(np.array([5.0, to_far]), [(0, 0), (0, 10)], math.inf)
    return [row], tour


def test_a_kept_target_stands_unless_what_was_seen_made_the_way_there_a_detour():
    kept = [(0, 10)]
    assert tour_targets(*_two_points(15.0), [(0, 5)], kept, seen=False)[0] == [(0, 10)]
    assert tour_targets(*_two_points(5.0 + DETOUR), [(0, 5)], kept, seen=True)[0] == [(0, 10)]
    assert tour_targets(*_two_points(15.0), [(0, 5)], kept, seen=True)[0] == [(0, 0)]
    assert tour_targets(*_two_points(15.0), [(0, 5)], [None], seen=True)[0] == [(0, 0)]


def _half_seen() -> tuple[Graph, np.ndarray]:
    """A 5 × 5 floor on the tours' graph (every cell one cell to enter): rows 0–2 seen free,
    rows 3–4 unknown."""
    known = np.full((5, 5), FREE, dtype=np.int8)
    known[3:] = UNKNOWN
    return Graph(np.full(known.shape, 10, dtype=np.int32)), known


def _seen_on_the_way(known: np.ndarray, cells: list[tuple[int, int]]) -> int:
    seen = np.zeros(known.shape, dtype=bool)
    for r, c in cells:
        seen[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2] = True
    return int(np.count_nonzero(seen & (known == UNKNOWN)))


def test_a_seeing_path_is_a_shortest_path_that_sweeps_the_unknown_edge_on_its_way():
    graph, known = _half_seen()
    path = seeing_path(graph, known, [(0, 0)], 0, (2, 4))
    assert path is not None and path.cost == 6.0 and len(path.cells) == 7
    assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in itertools.pairwise(path.cells))
    assert path.cells[:3] == [(0, 0), (1, 0), (2, 0)]  # down to the edge first, then along it
    assert _seen_on_the_way(known, path.cells) == 5  # all of row 3 (row 4 is out of sight)
    along_the_top = [(0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (1, 4), (2, 4)]
    assert _seen_on_the_way(known, along_the_top) == 2


def test_a_seeing_path_leaves_a_first_cell_to_its_holder_while_another_way_is_as_short():
    graph, known = _half_seen()
    path = seeing_path(graph, known, [(0, 0), (1, 0)], 0, (2, 4))
    assert path is not None and path.cells[1] == (0, 1) and path.cost == 6.0
    boxed = seeing_path(graph, known, [(0, 0), (1, 0), (0, 1)], 0, (2, 4))
    assert boxed is not None and boxed.cells[1] in {(1, 0), (0, 1)}  # the leader rule's case
    walled = Graph(np.where(np.arange(5)[None, :] == 2, 0, 10).repeat(5, axis=0).astype(np.int32))
    assert seeing_path(walled, known, [(0, 0)], 0, (2, 4)) is None


def test_with_tours_the_moves_sweep_where_a_plain_shortest_path_would_not():
    """The same step planned with the known map (tours) and without: the plain search's
    first move goes along the seen top row; the seeing one heads for the unknown edge."""
    graph, known = _half_seen()
    plain = search(graph, (0, 0), (2, 4), method="bidir-heap")
    assert plain is not None and plain.next_cell == (0, 1)
    _, moves, paths = cp_moves(
        graph, [(0, 0)], [(2, 4)], [6.0], [], method="bidir-heap", known=known
    )
    assert moves == [(1, 0)] and paths[0] is not None and len(paths[0].cells) == 7
