"""CP's coverage tours: without an actor, observers cover the unknown floor by the shortest
tours of viewpoints, split among them so that the longest is short.

A greedy nearest-frontier rule (the paper's C and NC, and CP's clusters) leaves slivers of
unknown cells behind that cost a trip back later; with a 3 × 3 radar the cheapest way to see a
floor is to sweep it in lanes three cells apart. Tours plan that sweep, optimistically:
1. The floor is taken as the observers' graph plus every unknown cell, free (as OA's route
   and D* Lite take it), each arc one cell.
2. Viewpoints: the cells of a lattice three cells apart (rows and columns 1, 4, 7, …, the last
   row and column added when the lattice leaves them unseen) on virgin floor, whose SVs
   hold at least LANE cells still to be seen, then, for the unknown cells no such viewpoint
   sees (a lattice cell on a wall, or on floor partly seen already), the cell that sees most
   of them, again and again (a greedy cover). Lanes are the cheapest sweep of open floor;
   where the floor is partly seen, a lattice cell may see one or two cells another walk
   sees anyway, and the cover serves better.
3. The viewpoints are split into one open tour per observer, from its own cell: insertion
   of the viewpoint whose cheapest insertion leaves the longest tour shortest (the step ends
   when the last cell is seen: the longest tour is what counts), then 2-opt within each tour.
   Each observer's first viewpoint of the last step, while it still sees an unknown cell,
   stays first in its tour (the commitment: no swapping back and forth), unless what was
   seen since makes the way there more than DETOUR cells longer than the straight one (a
   wall found in the way: holding on then cost a quarter more steps on the rooms arenas).
4. Each observer's target is its tour's first viewpoint; moves then follow CP's own rules
   (`cp.cp_moves`: the leader rule, then the moves cheapest first with reservations) on the
   optimistic graph, each first path the shortest way that sees most (`cp.seeing_path`).
   The first cell of every such path is a known free cell: an observer has sensed all four
   cells beside it.

No livelock, as CP's argument: in a step that reveals nothing, every target stays a viewpoint
and stays first (the detour rule applies only after something was seen); the leader rule
leaves the leader a free next cell, one cell nearer its target; standing on its viewpoint,
an observer sees an unknown cell. Each observer's costs to the viewpoints are its own bid
(`cp.Row`); the viewpoints and the costs between them are the known map's, so in auction
mode every peer computes the same tours from the same bids.

Tours are for small maps: past TOUR_WORK cell visits (viewpoints × cells, the searches
between viewpoints), CP assigns clusters instead.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.ndimage import convolve

from base.grid import UNKNOWN, Cell
from coordinator.cp import Row, path_costs, reachable
from coordinator.planning import TENTHS, Graph

#: Tours only while viewpoints × cells stays below this (the searches between viewpoints).
TOUR_WORK = 500_000
#: Maps of more cells than this never get tours (the viewpoints alone would cost too much).
TOUR_CELLS = 10_000
#: 2-opt passes per tour, at most (each pass applies the best reversal from one place).
TWO_OPT_PASSES = 200
#: A kept target is given up when something seen makes the way there longer than the
#: straight (Manhattan) way by more than this many cells.
DETOUR = 4.0
#: A lattice cell is a viewpoint only where its SV holds at least this many cells to be seen.
LANE = 7

_SV = np.ones((3, 3), dtype=np.int32)


class Tour(NamedTuple):
    """What tours are planned on in a step, the same for the coordinator and every peer."""

    graph: Graph  # the optimistic graph: the observers' graph and every unknown cell
    points: np.ndarray  # (V, 2) the viewpoints
    between: np.ndarray  # (V, V) the path costs between viewpoints, in cells


def lattice(size: int) -> list[int]:
    """Lattice lines three cells apart that see every line of `size`: 1, 4, 7, … and the
    last one when the lattice leaves it unseen."""
    lines = list(range(1, size, 3)) or [0]
    if size - 1 - lines[-1] > 1:
        lines.append(size - 1)
    return lines


def _around(mask: np.ndarray) -> np.ndarray:
    """How many cells of `mask` each cell's SV holds."""
    return convolve(mask.astype(np.int32), _SV, mode="constant")


def viewpoints(known: np.ndarray, standing: np.ndarray) -> np.ndarray:
    """The viewpoints (step 2) from which the `standing` cells (where an observer may stand
    on the optimistic graph, reachable) see every unknown cell any of them sees; (V, 2)."""
    need = (known == UNKNOWN) & (_around(standing) > 0)
    grid = np.zeros(known.shape, dtype=bool)
    grid[np.ix_(lattice(known.shape[0]), lattice(known.shape[1]))] = True
    chosen = grid & standing & (_around(need) >= LANE)
    left = need & (_around(chosen) == 0)
    extra: list[tuple[int, int]] = []
    while left.any():
        sees = np.where(standing, _around(left), 0)
        r, c = np.unravel_index(int(sees.argmax()), sees.shape)
        extra.append((int(r), int(c)))
        left[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2] = False
    points = np.argwhere(chosen)
    return np.vstack([points, np.array(extra, dtype=points.dtype).reshape(-1, 2)])


def tour_ground(graph: Graph, known: np.ndarray, observers: list[Cell]) -> Tour | None:
    """The optimistic graph, its viewpoints and the costs between them; None when the map is
    too large for tours or nothing is left to see."""
    cells = known.size
    if cells > TOUR_CELLS:
        return None
    costs = np.where((known == UNKNOWN) | (graph.costs > 0), int(TENTHS), 0)
    for cell in observers:
        costs[cell] = int(TENTHS)
    optimistic = Graph(costs)
    points = viewpoints(known, reachable(costs > 0, observers))
    if len(points) == 0 or len(points) * cells > TOUR_WORK:
        return None
    between = path_costs(optimistic, [(int(r), int(c)) for r, c in points])
    return Tour(optimistic, points, between[:, points[:, 0], points[:, 1]])


def tour_row(costs: np.ndarray, tour: Tour) -> Row:
    """An observer's bid from its path costs to every cell: its cost to each viewpoint."""
    near = costs[tour.points[:, 0], tour.points[:, 1]]
    cells = [(int(r), int(c)) for r, c in tour.points]
    return Row(np.asarray(near, dtype=float), cells, math.inf)


def split(start: np.ndarray, between: np.ndarray, firsts: list[int | None]) -> list[list[int]]:
    """Step 3: one open tour of viewpoint indices per observer. `start` is (observers, V), the
    observers' costs to the viewpoints; `firsts` each observer's kept first viewpoint."""
    n, count = start.shape
    tours: list[list[int]] = [[] for _ in range(n)]
    length = np.zeros(n)
    left = np.ones(count, dtype=bool)
    for o, first in enumerate(firsts):
        if first is not None and left[first] and math.isfinite(start[o, first]):
            tours[o], length[o] = [first], start[o, first]
            left[first] = False
    while left.any():
        pending = np.flatnonzero(left)
        best: tuple[tuple[float, float], int, int, int, float] | None = None
        for o in range(n):
            delta, where = _insertion(start[o], between, tours[o], pending, fixed=firsts[o])
            rest = max((length[k] for k in range(n) if k != o), default=0.0)
            longest = np.maximum(length[o] + delta, rest)
            j = int(np.lexsort((delta, longest))[0])
            key = (float(longest[j]), float(delta[j]))
            if math.isfinite(key[0]) and (best is None or key < best[0]):
                best = (key, o, int(pending[j]), int(where[j]), float(delta[j]))
        if best is None:
            break  # the rest nobody can reach
        _, o, point, at, delta_o = best
        tours[o].insert(at, point)
        length[o] += delta_o
        left[point] = False
    fixed = [1 if t and firsts[o] == t[0] else 0 for o, t in enumerate(tours)]
    return [_two_opt(start[o], between, t, fixed[o]) for o, t in enumerate(tours)]


def _insertion(
    start: np.ndarray,
    between: np.ndarray,
    tour: list[int],
    pending: np.ndarray,
    fixed: int | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Each pending viewpoint's cheapest insertion into one open tour: the added cost and the
    place (never before a kept first viewpoint). Row k of the table is the insertion before
    tour[k]; the last row, after the tour's end."""
    if not tour:
        return start[pending], np.zeros(len(pending), dtype=np.intp)
    t = np.asarray(tour)
    into = np.vstack([start[pending][None, :], between[np.ix_(t, pending)]])
    out = np.vstack([between[np.ix_(pending, t)].T, np.zeros((1, len(pending)))])
    old = np.concatenate([[start[t[0]]], between[t[:-1], t[1:]], [0.0]])
    table = into + out - old[:, None]
    if fixed is not None and fixed == tour[0]:
        table[0] = np.inf
    where = table.argmin(axis=0)
    return table[where, np.arange(len(pending))], where


def _two_opt(start: np.ndarray, between: np.ndarray, tour: list[int], fixed: int) -> list[int]:
    """2-opt on an open tour from the observer's cell (its first `fixed` viewpoints stay):
    reversing tour[i..j] trades the arcs into i and out of j for the arcs into j and out of i
    (costs are symmetric: every arc is one cell)."""
    n = len(tour)
    for _ in range(TWO_OPT_PASSES):
        t = np.array(tour)
        for i in range(fixed, n - 1):
            j = np.arange(i + 1, n)
            into_i = start[t[i]] if i == 0 else between[t[i - 1], t[i]]
            into_j = start[t[j]] if i == 0 else between[t[i - 1], t[j]]
            has_next = j < n - 1
            following = t[np.minimum(j + 1, n - 1)]
            gain = (
                into_i
                - into_j
                + np.where(has_next, between[t[j], following] - between[t[i], following], 0.0)
            )
            k = int(gain.argmax())
            if gain[k] > 1e-9:
                end = int(j[k])
                tour = tour[:i] + tour[i : end + 1][::-1] + tour[end + 1 :]
                break
        else:
            return tour
    return tour


def tour_targets(
    rows: list[Row],
    tour: Tour,
    observers: list[Cell],
    kept: list[Cell | None],
    seen: bool,
) -> tuple[list[Cell | None], list[float]]:
    """Every observer's target (its tour's first viewpoint) and its path cost to it. `kept`
    are the targets of the last step: those still viewpoints stay first, unless something
    was `seen` since and the way there is now a detour."""
    index = {(int(r), int(c)): v for v, (r, c) in enumerate(tour.points)}
    firsts = [None if k is None else index.get(k) for k in kept]
    start = np.array([r.near for r in rows])
    for o, (first, target) in enumerate(zip(firsts, kept, strict=True)):
        if seen and first is not None and target is not None:
            (r, c), (tr, tc) = observers[o], target
            if start[o, first] > abs(r - tr) + abs(c - tc) + DETOUR:
                firsts[o] = None
    tours = split(start, tour.between, firsts)
    targets: list[Cell | None] = [None] * len(rows)
    keys = [math.inf] * len(rows)
    for o, t in enumerate(tours):
        if t:
            targets[o], keys[o] = rows[o].cells[t[0]], float(start[o, t[0]])
    return targets, keys
