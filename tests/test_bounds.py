"""Lower bounds on N (sim/bounds.py): figures worked out by hand on tiny maps, the vectorised
code against a plain restatement of the definitions, and the step simulator's finished runs,
which must never beat them (the external check that the bounds really are bounds)."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest
from conftest import MAPS, grid
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.ndimage import label

from base.grid import FREE, Cell, adjacent
from base.mapfile import read_map
from base.policy import Policy
from base.scenario import Scenario
from sim.bounds import ActorBound, ExplorationBound, actor_bound, exploration_bound
from sim.experiments import GOAL, Row, actor_starts, exploration_starts
from sim.stepsim import EXPLORED, REACHED, run

# ---------------------------------------------------------------- by hand


# A walled corridor, the observer at its west end (1, 1):
#   ########
#   #o.....#
#   ########
# To be seen: rows 0–2 × cols 0–7 = 24 cells; SV(1, 1) holds 9 of them, so 15 are left:
# counting = ceil(15 / 3) = 5. Column 7 is in SV(y) only for y in column 6, 5 moves away:
# reach = 5. Walking east reveals exactly 3 cells a move, so every run takes exactly 5 steps.
CORRIDOR = """
    ########
    #......#
    ########
"""


def test_a_corridor_is_explored_exactly_as_fast_as_both_bounds_say():
    truth = grid(CORRIDOR)
    bound = exploration_bound(truth, [(1, 1)])
    assert bound == ExplorationBound(counting=5, reach=5)
    assert bound.value == 5
    for algorithm in ("C", "NC"):
        result = run(Scenario(truth, ((1, 1),)), Policy(algorithm=algorithm, escape=True))
        assert (result.status, result.steps) == (EXPLORED, 5)


# A 1-row corridor of 6 cells, the observer at (0, 0): SV(0, 0) is clipped to 2 cells, so 4 are
# left: counting = ceil(4 / 3) = 2; (0, 5) is seen first from (0, 4), 4 moves away: reach = 4.
def test_where_the_map_edge_clips_the_sv_the_reach_bound_is_the_tighter():
    truth = grid("......")
    bound = exploration_bound(truth, [(0, 0)])
    assert bound == ExplorationBound(counting=2, reach=4)
    assert bound.value == 4
    result = run(Scenario(truth, ((0, 0),)), Policy(escape=True))
    assert (result.status, result.steps) == (EXPLORED, 4)


# An open 5 × 5 room.
# One observer in the centre (2, 2): 25 to be seen, SV(2, 2) holds 9: counting = ceil(16 / 3)
# = 6; the corner (0, 0) is in SV(y) for y in {(0, 0), (0, 1), (1, 0), (1, 1)}, the nearest
# (1, 1) 2 moves away, and so for every corner: reach = 2.
# Two observers at (2, 1) and (2, 3): their SVs cover rows 1–3 (15 cells), 10 are left:
# counting = ceil(10 / 6) = 2; every cell of rows 0 and 4 is in the SV of a row-1 or row-3
# cell straight above or below an observer's SV, 1 move away: reach = 1.
ROOM = "\n".join(["....."] * 5)


def test_an_open_room_is_bounded_by_counting():
    truth = grid(ROOM)
    assert exploration_bound(truth, [(2, 2)]) == ExplorationBound(counting=6, reach=2)
    assert exploration_bound(truth, [(2, 1), (2, 3)]) == ExplorationBound(counting=2, reach=1)
    for starts in (((2, 2),), ((2, 1), (2, 3))):
        result = run(Scenario(truth, starts), Policy(escape=True))
        assert result.status == EXPLORED
        assert result.steps >= exploration_bound(truth, starts).value


# A wall between the actor and its observer:
#   a.g..      the actor at (0, 0), the goal at (0, 2)
#   ####.
#   o....      the observer at (2, 0)
# The actor's path is 2 moves, but the goal is outside both starts' SV. The observer's nearest
# cells whose SV holds (0, 2) are (0, 1), (0, 2), (0, 3); it reaches (0, 3) first, round the
# wall's east end: (2, 1) … (2, 4) in 4 moves, (1, 4), (0, 4), (0, 3): t(goal) = 7. The actor
# reaches (0, 1) at step 1 (t = 0: its own SV) and waits; the step-8 plan sees the goal free,
# so it stands on it at step max(1 + 1, 7 + 1) = 8. C and NC with MA do exactly that.
WALL = """
    .....
    ####.
    .....
"""


def test_a_wall_delays_the_actor_until_an_observer_has_seen_round_it():
    truth = grid(WALL)
    bound = actor_bound(truth, [(2, 0)], (0, 0), (0, 2))
    assert bound == ActorBound(path=2, seen=8)
    assert bound.value == 8
    for algorithm in ("C", "NC"):
        scenario = Scenario(truth, ((2, 0),), (0, 0), (0, 2))
        result = run(scenario, Policy(algorithm=algorithm, actor="MA", escape=True))
        assert (result.status, result.steps) == (REACHED, 8)


def test_an_actor_on_its_goal_needs_no_step():
    assert actor_bound(grid(ROOM), [(2, 2)], (0, 0), (0, 0)) == ActorBound(path=0, seen=0)


def test_a_goal_behind_a_wall_is_refused_in_a_sentence():
    truth = grid("""
        ..#..
        ..#..
    """)
    with pytest.raises(ValueError, match="cannot be reached"):
        actor_bound(truth, [(0, 0)], (1, 0), (1, 4))


def test_a_route_no_observer_can_ever_see_is_refused_in_a_sentence():
    # the observer is shut in at (0, 4): it sees only columns 3–4, never (2, 2) … (2, 4)
    truth = grid("""
        ...#.
        ...##
        .....
    """)
    with pytest.raises(ValueError, match="no observer can ever see"):
        actor_bound(truth, [(0, 4)], (0, 0), (2, 4))


def test_starts_off_the_free_cells_are_refused():
    truth = grid(CORRIDOR)
    with pytest.raises(ValueError, match="not a free cell"):
        exploration_bound(truth, [(0, 0)])
    with pytest.raises(ValueError, match="at least one observer"):
        exploration_bound(truth, [])


# ---------------------------------------------------------------- the definitions, restated


def bfs(truth: np.ndarray, start: Cell) -> dict[Cell, int]:
    """Moves from `start` to every free cell it can reach, one cell at a time."""
    seen = {start: 0}
    queue = deque([start])
    while queue:
        cell = queue.popleft()
        for n in adjacent(truth.shape, cell):
            if truth[n] == FREE and n not in seen:
                seen[n] = seen[cell] + 1
                queue.append(n)
    return seen


def sv(shape: tuple[int, int], cell: Cell) -> set[Cell]:
    r, c = cell
    return {
        (r + dr, c + dc)
        for dr in (-1, 0, 1)
        for dc in (-1, 0, 1)
        if 0 <= r + dr < shape[0] and 0 <= c + dc < shape[1]
    }


def sight(truth: np.ndarray, observers: list[Cell]) -> dict[Cell, float]:
    """t(x) as the brief words it: the min over observers of the moves to a free cell whose SV
    holds x (cells no observer can see are left out)."""
    times: dict[Cell, float] = {}
    for start in observers:
        for y, d in bfs(truth, start).items():
            for x in sv(truth.shape, y):
                times[x] = min(times.get(x, math.inf), d)
    return times


def plain_exploration_bound(truth: np.ndarray, observers: list[Cell]) -> ExplorationBound:
    to_see = set().union(*(sv(truth.shape, y) for o in observers for y in bfs(truth, o)))
    at_start = set().union(*(sv(truth.shape, o) for o in observers))
    times = sight(truth, observers)
    return ExplorationBound(
        math.ceil((len(to_see) - len(at_start)) / (3 * len(observers))),
        int(max(times[x] for x in to_see - at_start)) if to_see - at_start else 0,
    )


def plain_actor_seen(truth: np.ndarray, observers: list[Cell], actor: Cell, goal: Cell) -> int:
    """The earliest step on the goal, step by step: the cells the actor can stand on after
    step τ are those after τ − 1 and their free neighbours n with t(n) ≤ τ − 1 (another
    algorithm than the label-setting search, to check it)."""
    times = sight(truth, observers)
    for x in sv(truth.shape, actor):
        times[x] = 0
    here, step = {actor}, 0
    while goal not in here:
        step += 1
        here |= {
            n
            for c in here
            for n in adjacent(truth.shape, c)
            if truth[n] == FREE and times.get(n, math.inf) <= step - 1
        }
        assert step <= 4 * truth.size, "the goal is never reached"
    return step


# ---------------------------------------------------------------- random worlds


@st.composite
def worlds(draw, with_actor: bool = False):
    """A map up to 10 × 12 with about a quarter obstacles; 1–3 observers (and, with an actor,
    the actor and its goal) on free cells of one 4-connected component."""
    rows = draw(st.integers(2, 10))
    cols = draw(st.integers(2, 12))
    density = draw(st.sampled_from([0.15, 0.25, 0.35]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    truth = (rng.random((rows, cols)) < density).astype(np.int8)
    components, count = label(truth == FREE)  # 4-connected by default
    assume(count > 0)
    sizes = np.bincount(components.ravel())[1:]
    chosen = 1 + draw(st.integers(0, count - 1))
    extra = 2 if with_actor else 0
    observers = min(draw(st.integers(1, 3)), int(sizes[chosen - 1]) - extra)
    assume(observers >= 1)
    cells = [(int(r), int(c)) for r, c in np.argwhere(components == chosen)]
    picks = [cells[i] for i in rng.permutation(len(cells))[: observers + extra]]
    if with_actor:
        return Scenario(truth, tuple(picks[:observers]), picks[observers], picks[observers + 1])
    return Scenario(truth, tuple(picks))


SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# Finished runs on these worlds take at most ~70 steps; a run that cannot finish (a frontier
# cell seen across a wall, off the observers' component, or an observer corking the actor's
# only way in a dead end) escapes by EB until the guard, so the guard is kept short.
GUARD = 300


@SETTINGS
@given(worlds(with_actor=True))
def test_the_bounds_are_their_definitions(scenario):
    truth, observers = scenario.truth, list(scenario.observers)
    assert exploration_bound(truth, observers) == plain_exploration_bound(truth, observers)
    assert scenario.actor is not None and scenario.goal is not None
    bound = actor_bound(truth, observers, scenario.actor, scenario.goal)
    assert bound.path == bfs(truth, scenario.actor)[scenario.goal]
    assert bound.seen == plain_actor_seen(truth, observers, scenario.actor, scenario.goal)
    assert bound.value == bound.seen >= bound.path


@pytest.mark.parametrize("algorithm", ["C", "NC"])
@SETTINGS
@given(scenario=worlds())
def test_no_exploration_run_beats_the_exploration_bound(algorithm, scenario):
    result = run(scenario, Policy(algorithm=algorithm, escape=True), max_steps=GUARD)
    if result.status == EXPLORED:
        assert result.steps >= exploration_bound(scenario.truth, scenario.observers).value


@pytest.mark.parametrize("algorithm", ["C", "NC"])
@SETTINGS
@given(scenario=worlds(with_actor=True))
def test_no_actor_run_beats_the_actor_bound(algorithm, scenario):
    result = run(scenario, Policy(algorithm=algorithm, actor="MA", escape=True), max_steps=GUARD)
    if result.status == REACHED:
        assert scenario.actor is not None and scenario.goal is not None
        bound = actor_bound(scenario.truth, scenario.observers, scenario.actor, scenario.goal)
        assert result.steps >= bound.value


# ---------------------------------------------------------------- the paper's lab


@pytest.fixture(scope="module")
def lab() -> np.ndarray:
    return read_map(MAPS / "navlab.txt")


# the first §5.1 start for 1–4 observers, from ⟨4, 2⟩ down column 2, two rows apart: all 540
# cells are to be seen, the starts' SV cover 9, 15, 21, 27 (neighbours share a row), so
# counting = ceil((540 − 9) / 3) = 177, ceil(525 / 6) = 88, ceil(519 / 9) = 58, ceil(513 / 12) = 43
NAVLAB_EXPLORATION = {
    1: ExplorationBound(counting=177, reach=39),
    2: ExplorationBound(counting=88, reach=37),
    3: ExplorationBound(counting=58, reach=35),
    4: ExplorationBound(counting=43, reach=33),
}


@pytest.mark.parametrize("observers", [1, 2, 3, 4])
def test_navlab_exploration_bounds(lab, observers):
    starts = exploration_starts(observers)[0]
    bound = exploration_bound(lab, starts)
    assert bound == NAVLAB_EXPLORATION[observers]
    result = run(Scenario(lab, starts), Row(observers, "C", 30.0).policy())
    if result.status == EXPLORED:
        assert result.steps >= bound.value


def test_navlab_actor_bound(lab):
    # the observers start beside the actor and walk as fast, so they see its route one cell
    # ahead of it: the sight rule adds nothing to the 26-move path here
    starts, actor = actor_starts(3)[0]
    bound = actor_bound(lab, starts, actor, GOAL)
    assert bound == ActorBound(path=26, seen=26)
    result = run(Scenario(lab, starts, actor, GOAL), Row(3, "C", actor="MA").policy())
    assert result.status == REACHED
    assert result.steps >= bound.value
