"""CP, beyond the paper: observers go to frontier clusters by true path costs, assigned
optimally for the step, and keep their targets until something new is seen.

Without an actor, on maps of up to 10⁴ cells, the targets come from coverage tours instead
of steps 2–3 (`coordinator.tours`); the moves and the leader rule below are the same, each
observer's first path the shortest way that sees most (`seeing_path`).

Targets, chosen again whenever the known map changed since the last choice (else the last
ones stand: the commitment):
1. One Dijkstra per observer over the observers' graph (scipy's csgraph from every
   observer's cell at once): the path cost from each observer to every cell, in cells.
   The paper's V is the squared straight-line distance, blind to walls.
2. F in clusters: its 8-connected pieces, each cut into chunks of at most `CHUNK` cells.
   With OA, a cluster is worth, in cells of path, SCOUT times the weights of the actor's
   optimistic route's unknown cells that its cells' SVs cover (the first unknown cell
   weighs most): scouting. Without an actor every cluster is worth nothing more than its
   nearness: a worth per unknown cell measured worse (docs/experiments.md).
3. Every cluster is offered once per observer. Observer o in the j-th place of cluster c
   costs d(o, c) + CROWD · j − worth(c) · SHARE^j: a cluster gets crowded (the utility
   discount, in path costs). The minimum-cost assignment of observers to places
   (`base.assignment.assign`, scipy's `linear_sum_assignment` answer) is the step's.
   Each observer's target is its nearest cell of its cluster. Every observer's costs to
   the clusters are its own bid (`Row`): in auction mode each peer computes and sends its
   own, and every peer solves the same assignment from the same bids.

Moves: observers plan in the order of their path cost to their target, cheapest (the
leader) first, with reservations (`exploration.settle`). Before that, while the
leader's next cell holds another observer, the two swap targets.

No livelock, by construction (exploration without an actor). Let Φ be the pair (unknown
cells, the least path cost of an observer to its own target), compared in that order.
- In a step that reveals nothing, the known map and the graph stay as they were. So the
  targets stand. They are still frontier cells: an observer on a frontier cell senses the
  unknown cell of its SV, which would be a revelation.
- If the leader L's next cell holds observer p, then p lies on a shortest path from L to
  L's target, one arc (≥ 0.3) nearer it. After the swap, p's cost to its new target is
  below L's old one: the least cost falls. So the swaps end. (`lead` orders by keys that
  are exact or upper bounds, so the least key falls the same way.)
- The leader then plans first. Its next cell holds no robot (the actor's cell is blocked
  in the graph), and nobody reserved it. So it moves one arc nearer its target: the least
  cost falls again, by at least 0.3.
- Reaching a target means standing on a frontier cell, which reveals a cell.
- Hence Φ falls in every step. Unknown cells are finite, and costs are bounded, so F
  empties in a finite number of steps.
With an actor, the blind actor may stand in the leader's way or on a target. The argument
then rests on the actor's own progress (give-way takes it off the observers' paths).
Lost robots change the map, but only a finite number of times.
`tests/test_cp.py` runs CP on maps it generates and never finds a stall.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.ndimage import label
from scipy.sparse.csgraph import dijkstra

from base.assignment import assign
from base.grid import UNKNOWN, Cell, adjacent
from coordinator.exploration import aim, settle_moves
from coordinator.planning import TENTHS, Graph, Path, search

#: A cluster has at most this many frontier cells.
CHUNK = 8
#: Each further observer in a cluster pays this many cells more than the one before.
CROWD = 8.0
#: With OA: an unknown cell of the actor's route is worth this many cells of path ...
SCOUT = 50.0
#: ... times this, per unknown route cell before it (the first one matters most) ...
SCOUT_DECAY = 0.8
#: ... in full to a cluster that sees the cell, fading to nothing this many cells further ...
SCOUT_REACH = 4.0
#: ... and to each further observer in the cluster, this share of what it was to the one before.
SHARE = 0.25
#: The cost of a place nobody can reach: large, finite (the assignment wants finite costs).
_UNREACHABLE = 1e9

_SV = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)]
_EIGHT = np.ones((3, 3), dtype=bool)


class Commitment(NamedTuple):
    """The targets of the last step, in the team's order, and the unknown cells of the known
    map they were chosen on: while that count stays, nothing was seen and they stand."""

    targets: tuple[Cell | None, ...]
    unknown: int


def path_costs(graph: Graph, observers: list[Cell]) -> np.ndarray:
    """(observers, rows, cols): each observer's path cost in cells to every cell (inf: none)."""
    rows, cols = graph.costs.shape
    starts = [r * cols + c for r, c in observers]
    costs = dijkstra(graph.matrix, directed=True, indices=starts) / TENTHS
    return np.asarray(costs).reshape(len(observers), rows, cols)


def reachable(passable: np.ndarray, observers: list[Cell]) -> np.ndarray:
    """The passable cells 4-connected to some observer's cell."""
    labels, _ = label(passable)
    mine = {int(labels[cell]) for cell in observers} - {0}
    return np.isin(labels, list(mine))


def clusters(candidates: np.ndarray, scout: np.ndarray | None = None) -> list[np.ndarray]:
    """`pieces` of the candidate cells; with a route to scout, the cells that see one of
    its unknown cells are cut apart from those that do not, so that an observer's target in
    a scouting cluster (its nearest cell of it) sees what the actor needs."""
    if scout is None:
        return pieces(candidates)
    seers = np.zeros(candidates.shape, dtype=bool)
    seers.flat[covered(np.argwhere(scout > 0), candidates.shape)] = True  # an SV is symmetric
    seers &= candidates
    return pieces(seers) + pieces(candidates & ~seers)


def pieces(candidates: np.ndarray) -> list[np.ndarray]:
    """The candidate cells' 8-connected pieces, each cut into chunks of at most CHUNK cells
    around seeds spread by farthest-point sampling; each an (k, 2) array in row order."""
    labels, count = label(candidates, structure=_EIGHT)
    cells = np.argwhere(candidates)
    of = labels[candidates]
    out: list[np.ndarray] = []
    for piece in range(1, count + 1):
        group = cells[of == piece]
        parts = math.ceil(len(group) / CHUNK)
        if parts == 1:
            out.append(group)
            continue
        points = group.astype(float)
        seeds = [0]
        nearest = ((points - points[0]) ** 2).sum(axis=1)
        for _ in range(parts - 1):
            seeds.append(int(nearest.argmax()))
            nearest = np.minimum(nearest, ((points - points[seeds[-1]]) ** 2).sum(axis=1))
        to_seed = ((points[:, None, :] - points[seeds][None, :, :]) ** 2).sum(axis=2)
        owner = to_seed.argmin(axis=1)
        out.extend(group[owner == s] for s in range(parts) if np.any(owner == s))
    return out


def covered(cells: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The flat indices of the cells the SVs of `cells` cover, each once."""
    rows, cols = shape
    around = (cells[:, None, :] + np.asarray(_SV)[None, :, :]).reshape(-1, 2)
    inside = (around[:, 0] >= 0) & (around[:, 0] < rows) & (around[:, 1] >= 0)
    inside &= around[:, 1] < cols
    around = around[inside]
    return np.unique(around[:, 0] * cols + around[:, 1])


def worths(
    groups: list[np.ndarray], shape: tuple[int, int], scout: np.ndarray | None
) -> np.ndarray:
    """Each cluster's scouting worth, in cells of path (zeros without a route to scout):
    SCOUT times the weights of the actor's route's unknown cells its cells' SVs cover. When
    no cluster sees any of them yet, a route cell draws the clusters near it instead, in
    full within its SV, fading to nothing SCOUT_REACH cells further (else a lone observer
    wanders off while the actor waits, and back when the route swings)."""
    if scout is None:
        return np.zeros(len(groups))
    weight = SCOUT * scout.ravel()
    seen = np.array([weight[covered(g, shape)].sum() for g in groups])
    if seen.any():
        return seen
    wanted = np.argwhere(scout > 0)
    wanted_weight = SCOUT * scout[tuple(wanted.T)]
    near = []
    for group in groups:
        gap = np.sqrt(((group[:, None, :] - wanted[None, :, :]) ** 2).sum(axis=2)).min(axis=0)
        near.append(float((wanted_weight * np.clip(1 - (gap - 1.5) / SCOUT_REACH, 0, 1)).sum()))
    return np.array(near)


def route_weights(known: np.ndarray, route: Path | None) -> np.ndarray | None:
    """The scouting weights of the actor's optimistic route: its unknown cells, the first 1,
    each later one SCOUT_DECAY times the one before."""
    if route is None:
        return None
    weights = np.zeros(known.shape)
    k = 0
    for cell in route.cells:
        if known[cell] == UNKNOWN:
            weights[cell] = SCOUT_DECAY**k
            k += 1
    return weights if k else None


class Row(NamedTuple):
    """One observer's bid: its path cost to each cluster (its nearest cell of it) and that
    cell; and its path cost to its kept target (inf: none). Each observer's own Dijkstra
    makes it: in auction mode each peer sends its own."""

    near: np.ndarray  # (clusters,)
    cells: list[Cell]
    kept: float


def row(costs: np.ndarray, groups: list[np.ndarray], kept: Cell | None) -> Row:
    """An observer's bid from its path costs to every cell."""
    near, cells = [], []
    for group in groups:
        own = costs[tuple(group.T)]
        best = int(np.argmin(own))
        near.append(float(own[best]))
        cells.append((int(group[best, 0]), int(group[best, 1])))
    return Row(np.asarray(near), cells, math.inf if kept is None else float(costs[kept]))


def committed(
    commitment: Commitment | None,
    known: np.ndarray,
    candidates: np.ndarray,
    graph: Graph,
    observers: list[Cell],
) -> list[Cell | None] | None:
    """The last step's targets, if they stand: nothing was seen since, each is still a
    target cell in its observer's part of the graph, and no idle observer can now reach a
    target cell (without an actor, parts change only with what is seen)."""
    if commitment is None or len(commitment.targets) != len(observers):
        return None
    if commitment.unknown != int(np.count_nonzero(known == UNKNOWN)):
        return None
    parts, _ = label(graph.costs > 0)
    for o, t in enumerate(commitment.targets):
        mine = parts[observers[o]]
        if t is None and mine and np.any(candidates & (parts == mine)):
            return None  # the actor let an idle observer out: choose again
        if t is not None and not (candidates[t] and parts[t] == mine > 0):
            return None
    return list(commitment.targets)


def choose(rows: list[Row], worth: np.ndarray) -> tuple[list[Cell | None], list[float]]:
    """Step 3: the optimal assignment of observers to the clusters' places; every observer's
    target (its nearest cell of its cluster) and its path cost to it."""
    n = len(rows)
    near = np.array([r.near for r in rows])
    columns: list[tuple[int, int]] = [(c, j) for c in range(len(worth)) for j in range(n)]
    matrix = np.empty((n, len(columns)))
    for k, (c, j) in enumerate(columns):
        matrix[:, k] = near[:, c] - worth[c] * SHARE**j + CROWD * j
    matrix[~np.isfinite(matrix)] = _UNREACHABLE
    chosen, picked = assign(matrix)
    targets: list[Cell | None] = [None] * n
    keys = [math.inf] * n
    for o, k in zip(chosen.tolist(), picked.tolist(), strict=True):
        c, _ = columns[k]
        if np.isfinite(near[o, c]):
            targets[o], keys[o] = rows[o].cells[c], float(near[o, c])
    return targets, keys


def cp_targets(
    graph: Graph,
    known: np.ndarray,
    candidates: np.ndarray,
    observers: list[Cell],
    commitment: Commitment | None,
    scout: np.ndarray | None = None,
) -> tuple[list[Cell | None], list[float]]:
    """The step's targets (kept, or chosen again) and each observer's path cost to its own.

    `graph` is the observers' graph with the closed cells and the actor's cell blocked;
    `candidates` the cells that may be targets (F without the actor's cell)."""
    costs = path_costs(graph, observers)
    kept = committed(commitment, known, candidates, graph, observers)
    if kept is not None:
        return kept, [row(costs[o], [], t).kept for o, t in enumerate(kept)]
    groups = clusters(candidates, scout)
    if not groups:
        return [None] * len(observers), [math.inf] * len(observers)
    rows = [row(costs[o], groups, None) for o in range(len(observers))]
    return choose(rows, worths(groups, known.shape, scout))


def lead(
    graph: Graph,
    observers: list[Cell],
    targets: list[Cell | None],
    keys: list[float],
    *,
    method: str,
    known: np.ndarray | None = None,
) -> tuple[list[Cell | None], list[int]]:
    """The leader rule: while the cheapest observer's next cell holds another observer, the
    two swap targets. The targets after the swaps and the planning order, leader first.

    `keys` are the observers' path costs to their own targets. After a swap, the other's key
    is exact (it stands on the leader's shortest path: the leader's key less the arc into its
    cell), the leader's an upper bound (one arc, then the other's old path); every peer can
    work both out, and the least key still falls with every swap. With the `known` map
    (tours), the leader's path is its `first_path`, the one it will walk."""
    targets, keys = list(targets), list(keys)
    at = {cell: o for o, cell in enumerate(observers)}
    for _ in range(len(observers) ** 2):  # each swap lowers the least key: they end
        leader = min(range(len(observers)), key=lambda o: (keys[o], o))
        target = targets[leader]
        if target is None or not math.isfinite(keys[leader]):
            break
        path = first_path(graph, observers, leader, target, method=method, known=known)
        other = None if path is None else at.get(path.next_cell)
        if other is None or other == leader:
            break
        arc = float(graph.costs[observers[other]]) / TENTHS
        targets[leader], targets[other] = targets[other], targets[leader]
        keys[leader], keys[other] = arc + keys[other], keys[leader] - arc
    order = sorted(range(len(observers)), key=lambda o: (keys[o], o))
    return targets, order


def cp_moves(
    graph: Graph,
    observers: list[Cell],
    targets: list[Cell | None],
    keys: list[float],
    others: list[Cell],
    *,
    method: str,
    known: np.ndarray | None = None,
) -> tuple[list[Cell | None], list[Cell], list[Path | None]]:
    """The targets after the leader rule, and every observer's next cell and path, planned
    leader first with reservations; `others` are robots planned elsewhere (the actor). With
    the `known` map (tours), the first paths are `seeing_path`s."""
    targets, order = lead(graph, observers, targets, keys, method=method, known=known)
    aim(graph, observers, targets)
    first = [
        None
        if target is None
        else first_path(graph, observers, o, target, method=method, known=known)
        for o, target in enumerate(targets)
    ]
    moves, paths = settle_moves(graph, observers, targets, first, order, others, method=method)
    return targets, moves, paths


def first_path(
    graph: Graph,
    observers: list[Cell],
    who: int,
    target: Cell,
    *,
    method: str,
    known: np.ndarray | None = None,
) -> Path | None:
    """Observer `who`'s path to its target before any reservation: a `seeing_path` with the
    `known` map (tours), else a shortest path as `search` finds it."""
    if known is not None:
        return seeing_path(graph, known, observers, who, target)
    return search(graph, observers[who], target, method=method, who=who)


def seeing_path(
    graph: Graph, known: np.ndarray, observers: list[Cell], who: int, target: Cell
) -> Path | None:
    """Of the shortest paths from observer `who`'s cell to `target`, the one that sees most
    on the way, greedily: each next cell is the one whose SV holds most unknown cells the
    path has not passed yet (ties in ADJACENT order), and the first one holds no other
    observer where some shortest path's first cell holds none (the leader rule's premise:
    the leader's next cell is free unless every shortest way is taken). A walk to a
    viewpoint then sweeps what it passes: CP's steps fell by 2–4 % on the tuning arenas
    (docs/experiments.md). None when the target is out of reach."""
    shape = graph.costs.shape
    start = observers[who]
    matrix = graph.matrix.T  # arcs reversed: the costs to the target from every cell
    to = dijkstra(matrix, directed=True, indices=target[0] * shape[1] + target[1])
    to = np.asarray(to).reshape(shape)
    if not np.isfinite(to[start]):
        return None
    unseen = known == UNKNOWN
    held = set(observers) - {start}
    cells = [start]
    while cells[-1] != target:
        here = cells[-1]
        unseen[_sv(here)] = False  # seen by the path through it
        best: tuple[tuple[bool, int], Cell] | None = None
        for cell in adjacent(shape, here):
            arc = graph.costs[cell]
            if arc == 0 or to[here] - to[cell] != arc:
                continue  # not on a shortest way
            free = len(cells) > 1 or cell not in held
            key = (free, int(np.count_nonzero(unseen[_sv(cell)])))
            if best is None or key > best[0]:
                best = (key, cell)
        assert best is not None  # a finite cost has a next cell on a shortest way
        cells.append(best[1])
    return Path(cells, float(to[start]) / TENTHS)


def _sv(cell: Cell) -> tuple[slice, slice]:
    """The cells of `cell`'s SV, as an index of the map."""
    r, c = cell
    return slice(max(r - 1, 0), r + 2), slice(max(c - 1, 0), c + 2)
