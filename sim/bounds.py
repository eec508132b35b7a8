"""Lower bounds on N, the number of steps a mission needs, for one map and one start.

They hold for every algorithm the loop of `coordinator/mission.py` can run, because they use
only what the loop cannot escape: each step every robot moves at most one cell (4-connected,
over free cells), an observer senses the SV (the 3 × 3 block around its cell) after moving, the
start cells' SV is known before step 1, and the blind actor enters a cell only once the map
known after the previous step shows it free. Other robots in the way, the goal closed to the
observers and the algorithms' choices only make runs longer, so the bounds ignore them.
Set beside measured runs, they say how far an algorithm is from what no algorithm can beat.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import minimum_filter
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from base.grid import ADJACENT, FREE, Cell, inside

#: one move shifts a 3 × 3 SV by one cell: at most 3 cells of the new SV are new
NEW_PER_MOVE = 3


@dataclass(frozen=True)
class ExplorationBound:
    """Two lower bounds on N for an exploration run that ends `explored`.

    `counting`: the cells still to be seen after the start, shared out at 3 new cells per
    observer and step. `reach`: the steps the team needs before the last of those cells is in
    some observer's SV, with every observer walking straight to it.
    """

    counting: int
    reach: int

    @property
    def value(self) -> int:
        """The tighter of the two bounds."""
        return max(self.counting, self.reach)


@dataclass(frozen=True)
class ActorBound:
    """Two lower bounds on N for an actor run that ends `reached`.

    `path`: the actor's shortest path to the goal on the true map, in moves. `seen`: the
    earliest step at which the actor can stand on the goal when it may enter a cell only after
    some observer could have seen it (never less than `path`).
    """

    path: int
    seen: int

    @property
    def value(self) -> int:
        """The tighter of the two bounds."""
        return max(self.path, self.seen)


def _check_starts(truth: np.ndarray, cells: Sequence[Cell], who: str) -> None:
    """Raise ValueError unless every cell is inside the map and free."""
    for cell in cells:
        if not inside(truth.shape, cell) or truth[cell] != FREE:
            raise ValueError(f"the {who} start {cell} is not a free cell of the map")


def move_distances(truth: np.ndarray, sources: Sequence[Cell]) -> np.ndarray:
    """For each source, every cell's distance in moves (4-connected, over free cells of
    `truth`); obstacles and cells out of reach are +inf. Shape (len(sources), rows, cols)."""
    rows, cols = truth.shape
    free = truth == FREE
    index = np.arange(truth.size).reshape(truth.shape)
    right = free[:, :-1] & free[:, 1:]
    down = free[:-1, :] & free[1:, :]
    tails = np.concatenate([index[:, :-1][right], index[:-1, :][down]])
    heads = np.concatenate([index[:, 1:][right], index[1:, :][down]])
    graph = csr_matrix(
        (np.ones(len(tails)), (tails, heads)), shape=(truth.size, truth.size), dtype=float
    )
    starts = [r * cols + c for r, c in sources]
    found = shortest_path(graph, directed=False, unweighted=True, indices=starts)
    return np.asarray(found, dtype=float).reshape(len(starts), rows, cols)


def sight_times(truth: np.ndarray, observers: Sequence[Cell]) -> np.ndarray:
    """Every cell's earliest step after which an observer can have sensed it: the fewest moves
    any observer needs to reach a free cell whose SV holds the cell (+inf if none can).

    An observer that has moved d cells has sensed at the end of step d, and x is in SV(y)
    exactly when y is in SV(x), so this is a 3 × 3 minimum filter over the observers' nearest
    distance field. The start cells' SV come out 0: they are sensed before step 1.
    """
    nearest = move_distances(truth, observers).min(axis=0)
    return minimum_filter(nearest, size=3, mode="constant", cval=math.inf)


def exploration_bound(truth: np.ndarray, observers: Sequence[Cell]) -> ExplorationBound:
    """Lower bounds on N for exploring `truth` from the observers' start cells.

    A run ends `explored` only when every free cell the observers can reach, and its SV, is
    known: those cells are the ones to be seen. The starts' SV are seen before step 1; after
    that each observer reveals at most 3 new cells a step (`counting`), and the last of them is
    seen no sooner than its sight time (`reach`).
    """
    if not observers:
        raise ValueError("an exploration bound needs at least one observer")
    _check_starts(truth, observers, "observer's")
    sight = sight_times(truth, observers)
    to_see = np.isfinite(sight)
    at_start = int(np.count_nonzero(sight == 0))
    still = int(np.count_nonzero(to_see)) - at_start
    counting = -(-still // (NEW_PER_MOVE * len(observers)))  # ceil, in integers
    reach = int(sight[to_see].max())  # the starts are always to be seen
    return ExplorationBound(counting, reach)


def actor_bound(
    truth: np.ndarray, observers: Sequence[Cell], actor: Cell, goal: Cell
) -> ActorBound:
    """Lower bounds on N for the actor to reach `goal` from `actor` while `observers` explore.

    t(x), the earliest step after which x can be known, is 0 in the SV of an observer's or of
    the actor's start, else the observers' sight time. The step-τ plan uses the map known after
    step τ − 1, so the actor enters x at step τ only if t(x) ≤ τ − 1; it moves at most one cell
    a step and may wait, so the earliest arrival at a cell n from its neighbour c is
    max(arrival(c) + 1, t(n) + 1), found exactly by a label-setting search (arrivals only grow
    along a route, as in Dijkstra's algorithm).

    Raises ValueError when the goal cannot be reached on the true map, or when no observer can
    ever see a route to it (the actor could then never reach it: the bound would be infinite).
    """
    if not observers:
        raise ValueError("an actor bound needs at least one observer")
    _check_starts(truth, observers, "observer's")
    _check_starts(truth, [actor], "actor's")
    _check_starts(truth, [goal], "goal's")
    path = move_distances(truth, [actor])[0][goal]
    if not math.isfinite(path):
        raise ValueError(f"the goal {goal} cannot be reached from the actor's start {actor}")
    known = sight_times(truth, observers)
    r, c = actor
    known[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2] = 0  # the actor's SV, known at start
    arrival = np.full(truth.shape, math.inf)
    arrival[actor] = 0
    queue: list[tuple[int, Cell]] = [(0, actor)]
    while queue:
        when, cell = heapq.heappop(queue)
        if cell == goal:
            return ActorBound(int(path), when)
        if when > arrival[cell]:
            continue  # a stale entry: the cell was settled earlier
        for dr, dc in ADJACENT:
            step = (cell[0] + dr, cell[1] + dc)
            if not inside(truth.shape, step) or truth[step] != FREE:
                continue
            if not math.isfinite(known[step]):
                continue  # no observer can ever see it: the actor never enters it
            then = max(when + 1, int(known[step]) + 1)
            if then < arrival[step]:
                arrival[step] = then
                heapq.heappush(queue, (then, step))
    raise ValueError(
        f"no observer can ever see a route from the actor's start {actor} to the goal {goal}"
    )
