"""Exact shortest paths over the explored cells (SPEC §4.4–4.5).

The graph is directed: an arc u → v joins 4-adjacent explored free cells and weighs what
it costs to *enter* v — for observers 0.3 into a frontier cell and 1 into an interior one,
for the actor 1 everywhere. Weights are kept in integer tenths (3 and 10), so costs add
up exactly and every method agrees to the last bit; `Path.cost` is reported in cells.

Methods: the paper's four versions (`scan`, `heap`, `bidir-scan`, `bidir-heap`), `astar`,
`csgraph` (scipy.sparse.csgraph for large maps) and `auto`. All are exact. The backward
half of a bidirectional search runs on reversed arcs and stops only when the two queue
heads together cannot beat the best meeting found (the paper stopped at the first
meeting, which can miss the optimum).

On a large map `auto` may also be *guided*: an A* whose heuristic is a distance field to the
goal computed once, on an earlier map with every unknown cell taken as a frontier cell and
no cell blocked (`Guides`, kept by `coordinator.incremental.PlanState`). Exploring only
raises entry costs (an unknown cell becomes a frontier, interior or obstacle cell; a frontier
cell becomes interior; reservations block cells), so such a field never overestimates and
stays consistent for the rest of the mission: the search is exact, and while the map near
the path is unchanged it settles little more than the path itself. Which of several equal
paths it returns depends on when the field was made. A robot searching again for the goal
of its last guided path first looks along the rest of that path: when its cost equals the
field's lower bound, no path is shorter, and it is the answer without a search.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal, NamedTuple, Protocol

import numpy as np
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra

from base.grid import FREE, Cell, frontier_mask, inside
from base.policy import METHODS

Role = Literal["observer", "actor"]

FRONTIER_ARC = 3  # 0.3 cells, in tenths
INTERIOR_ARC = 10  # 1 cell, in tenths
TENTHS = 10.0

#: `auto`'s cost model, in µs, fitted to `seeingeye bench planning` (its "auto" table) on
#: this machine: bidir-heap settles about 1.6 · (Manhattan distance)² nodes, or the whole map
#: if that is smaller, at ~0.8 µs each; scipy works through every cell at ~0.2 µs, plus
#: ~100 µs to build the matrix and call it.
PY_US_PER_NODE = 0.8
PY_NODES_PER_DIST2 = 1.6
SCIPY_US_PER_CELL = 0.2
SCIPY_US_FIXED = 100.0
#: Guided searches only on maps at least this large, where a scipy search costs ~5 ms or
#: more; on smaller maps every search stays what `auto` chose before guides existed.
GUIDED_CELLS = 25_000
#: A guide is made for a search `python_us` expects to take this long or longer.
GUIDE_US = 1000.0
#: A guided search gives up after settling this many times the cells its guide foresees
#: (+ 100); the guide is dropped and the search done unguided.
GUIDE_BUDGET = 4
#: What a robot's guided search for a goal new to it costs, in µs per cell of Manhattan
#: distance (17–21 in the end game of `seeingeye bench scale`'s 316 × 316 mission).
NEW_GOAL_US_PER_CELL = 18.0
#: An unguided search on a map with guides settles at most `GUIDE_BUDGET` times the nodes
#: the cost model expects, plus this many, before a guide is made for it.
BIDIR_SLACK = 1000


@dataclass(frozen=True)
class Path:
    """A shortest path: `cells` from start to goal inclusive, 4-adjacent; `cost` in cells."""

    cells: list[Cell]
    cost: float

    @property
    def next_cell(self) -> Cell:
        """The first move (the start itself for a path of one cell)."""
        return self.cells[1] if len(self.cells) > 1 else self.cells[0]


def arc_costs(known: np.ndarray, role: Role, unknown: np.ndarray | None = None) -> np.ndarray:
    """Cost in tenths of entering each cell; 0 where the cell is not a node (not explored free).

    `unknown` may pass `unknown_neighbours(known)` when the caller has it already.
    """
    free = known == FREE
    costs = np.where(free, INTERIOR_ARC, 0).astype(np.int32)
    if role == "observer":
        frontier = frontier_mask(known) if unknown is None else free & (unknown > 0)
        costs[frontier] = FRONTIER_ARC
    elif role != "actor":
        raise ValueError(f"role must be 'observer' or 'actor', not {role!r}")
    return costs


def shortest_path(
    known: np.ndarray,
    start: Cell,
    goal: Cell,
    *,
    role: Role = "observer",
    method: str = "auto",
) -> Path | None:
    """The cheapest path from start to goal over explored free cells, or None if there is none.

    `known` is an int8 grid of −1 / 0 / 1; cells are 0-based (row, col).
    """
    return search(arc_costs(known, role), start, goal, method=method)


def search(
    graph: Graph | np.ndarray,
    start: Cell,
    goal: Cell,
    *,
    method: str = "auto",
    who: int | None = None,
    keep: bool = False,
) -> Path | None:
    """Shortest path on a Graph (or a grid of entry costs in tenths, 0 = not a node).

    `who` names the robot searching (its index in the team): with `auto` on a large graph
    with guides, the search goes as `_on_guides` says. With `keep` a guide that proves poor
    is kept all the same: the search goes around cells blocked for this step only (a path
    planned again around reservations), and the guide is good again next step."""
    if not isinstance(graph, Graph):
        graph = Graph(graph)
    for name, cell in (("start", start), ("goal", goal)):
        if not inside(graph.costs.shape, cell):
            raise ValueError(f"{name} {cell} is outside the {graph.costs.shape} map")
    guides = graph.guides if graph.costs.size >= GUIDED_CELLS and who is not None else None
    if method == "auto":
        method = "csgraph" if graph.shares(goal) else choose_method(graph.costs.size, start, goal)
    else:
        guides = None
    try:
        planner = PLANNERS[method]
    except KeyError:
        raise ValueError(f"unknown method {method!r}; choose from {', '.join(METHODS)}") from None
    if graph.costs[start] == 0 or graph.costs[goal] == 0:
        return None
    if start == goal:
        return Path([start], 0.0)
    if guides is not None:
        assert who is not None
        return _on_guides(graph, start, goal, guides, who, planner, keep=keep)
    return planner(graph, start, goal)


def _on_guides(
    g: Graph,
    start: Cell,
    goal: Cell,
    guides: Guides,
    who: int,
    planner: Planner,
    *,
    keep: bool = False,
) -> Path | None:
    """`auto` on a large map with guides: the robot's guide if it has one, or a new one if
    the way looks long; else bidirectional within a budget, and past it (a goal near as the
    crow flies, far on the map) a new guide. A guided search past its budget (the guide
    poor there: made far away, or the goal walled off since) drops the guide; when it was a
    nearby goal's field, shifted, the search goes on with a field of the goal's own, else it
    is left to `planner`, `auto`'s choice without guides. A path found around this step's
    reservations (`keep`) is kept as the robot's last path all the same: it is the one the
    robot follows. Robots new to a goal that `Graph.aim` found worth one scipy search from
    it read their paths from that (`Graph.tree`)."""
    if g.shares(goal):  # many robots new to this goal: one search from it serves them all
        read = _csgraph(g, start, goal)
        if read is not None:
            guides.keep_path(who, goal, g.nodes(read))
        return read
    expected = python_us(g.costs.size, start, goal)
    kept = guides.guide(who, start, goal, make=False)
    guide = kept or guides.guide(who, start, goal, make=expected >= GUIDE_US)
    if guide is None:
        budget = int(GUIDE_BUDGET * expected / PY_US_PER_NODE) + BIDIR_SLACK
        found = _bidirectional(g, start, goal, True, budget)
        if found is not False:
            return found
        guide = guides.guide(who, start, goal, make=True)
        assert guide is not None
    if not keep and (again := _still_shortest(g, start, guides.last_path(who, goal), guide)):
        guides.keep_path(who, goal, again[1])
        return again[0]
    found = _guided(g, start, goal, guide)
    if found is not False:
        if found is not None:  # kept even around reservations: the path the robot follows
            guides.keep_path(who, goal, g.nodes(found))
        return found
    if not keep:
        guides.drop(who, goal)
        if guide.shift or guide is kept:  # another goal's field, or one made on an older
            # map: one of the goal's own, made now, is worth it
            own = guides.guide(who, start, goal, make=True, own=True)
            found = False if own is None else _guided(g, start, goal, own)
            if found is not False:
                return found
    return planner(g, start, goal)


def _still_shortest(
    g: Graph, start: Cell, nodes: list[int] | None, guide: Guide
) -> tuple[Path, list[int]] | None:
    """The rest of a robot's last path from where it stands now (`nodes`, padded flat
    indices), if that is still a shortest path: every cell of it still a node, and its cost
    down to the guide's lower bound, below which no path can go. Nothing is searched: a
    robot walking on to the same goal over a map that did not change on its way pays for one
    look along its path."""
    if nodes is None:
        return None
    here = g.index(start)
    try:
        rest = nodes[nodes.index(here) :]
    except ValueError:
        return None  # pushed off its path: a robot in the way, a move refused
    flat, cost = g.flat, 0
    for node in rest[1:]:
        entry = flat[node]
        if not entry:
            return None  # a cell blocked, or found an obstacle
        cost += entry
    if cost != max(guide.costs[here] - guide.shift, 0):
        return None  # a cell of it dearer now, or the guide too loose to tell
    return g.path(rest, cost), rest


def python_us(cells: int, start: Cell, goal: Cell) -> float:
    """What a bidirectional search is expected to take, in µs (the cost model above)."""
    d = abs(start[0] - goal[0]) + abs(start[1] - goal[1])
    return PY_US_PER_NODE * min(PY_NODES_PER_DIST2 * d * d, cells)


def choose_method(cells: int, start: Cell, goal: Cell) -> str:
    """`auto`: the method expected fastest for this map size and these endpoints."""
    scipy = SCIPY_US_PER_CELL * cells + SCIPY_US_FIXED
    return "bidir-heap" if python_us(cells, start, goal) < scipy else "csgraph"


# --- the graph, in the forms the searches need ------------------------------------------
#
# The pure-Python searches read a padded, flattened list of costs: a border of absent cells
# means the four neighbours of node p are always p ± 1 and p ± width, with no bounds checks
# in the inner loops. scipy reads a CSR matrix. Both are built on first use and kept in step
# with `block`, so a step can plan every robot on one graph.


class Guides(Protocol):
    """Distance fields to goals, for guided searches (`coordinator.incremental.PlanState`)."""

    def guide(
        self, who: int, start: Cell, goal: Cell, *, make: bool, own: bool = False
    ) -> Guide | None:
        """Robot `who`'s guide to `goal`, made now (reaching `start`) if `make` and none is
        kept; None otherwise. With `own`, a field made for this goal, never one of a goal
        nearby shifted to serve it."""

    def drop(self, who: int, goal: Cell) -> None:
        """Forget robot `who`'s guide to `goal` (it proved poor)."""

    def aim(self, observers: list[Cell], targets: list[Cell | None]) -> dict[Cell, float]:
        """This step's targets: a field to a goal reaches as far as the farthest observer
        heading there (robots sharing a goal share its field, and every peer of an auction,
        knowing every target, makes the same field for its own robot). Returns, by goal,
        what the guided searches of the robots new to it are expected to cost, in µs (a
        robot that kept its goal mostly reads its last path again: `Graph.aim`)."""

    def last_path(self, who: int, goal: Cell) -> list[int] | None:
        """The padded flat indices of robot `who`'s last guided path to `goal`, if kept."""

    def keep_path(self, who: int, goal: Cell, nodes: list[int]) -> None:
        """Robot `who`'s guided path to `goal` (padded flat indices), for its next search."""


class Graph:
    """Entry costs in tenths over a grid (0 = not a node), built once, cells blockable.

    `flat` may hand over the padded list already made (a `PlanState` keeps one from step to
    step); the cells `block` removes from it are then noted in `blocked`, for the owner to
    put back."""

    __slots__ = (
        "_flat",
        "_matrix",
        "_reversed",
        "_shared",
        "_trees",
        "blocked",
        "costs",
        "guides",
        "width",
    )

    def __init__(
        self,
        costs: np.ndarray,
        *,
        flat: list[int] | None = None,
        guides: Guides | None = None,
    ) -> None:
        self.costs = np.array(costs, dtype=np.int32)
        self.width = self.costs.shape[1] + 2
        self._flat = flat
        self._matrix: csr_array | None = None
        self._reversed: csr_array | None = None
        self._trees: dict[Cell, tuple[np.ndarray, np.ndarray]] = {}  # since the last block
        self._shared: set[Cell] = set()  # goals whose robots share a tree, until a block
        self.blocked: list[int] = []
        self.guides = guides

    @property
    def flat(self) -> list[int]:
        if self._flat is None:
            self._flat = np.pad(self.costs, 1).ravel().tolist()
        return self._flat

    @property
    def matrix(self) -> csr_array:
        if self._matrix is None:
            self._matrix = csgraph_matrix(self.costs)
        return self._matrix

    def aim(self, observers: list[Cell], targets: list[Cell | None]) -> None:
        """This step's targets, before the first search (and the guides', if any). Robots
        heading for one goal whose own searches together are expected to cost more than one
        scipy search read their paths from the goal's `tree` instead, while no cell is
        blocked after this. On a map with guides, only the searches of robots new to a goal
        count (`Guides.aim`)."""
        new = {} if self.guides is None else self.guides.aim(observers, targets)
        if self.guides is not None and self.costs.size >= GUIDED_CELLS:
            expected = new
        else:  # no guides in the searches: every robot searches on its own
            expected = {}
            for cell, target in zip(observers, targets, strict=True):
                if target is not None:
                    us = python_us(self.costs.size, cell, target)
                    expected[target] = expected.get(target, 0.0) + us
        scipy = SCIPY_US_PER_CELL * self.costs.size + SCIPY_US_FIXED
        self._shared = {goal for goal, us in expected.items() if us >= scipy}

    def shares(self, goal: Cell) -> bool:
        """Whether the robots heading for `goal` share its tree now (`aim`)."""
        return goal in self._shared

    def tree(self, goal: Cell) -> tuple[np.ndarray, np.ndarray]:
        """Every cell's least cost to `goal` in tenths (∞ where no way leads there) and its
        next cell on such a way (flat indices): scipy's Dijkstra from the goal on the
        reversed arcs, made once for the robots heading there until a cell is blocked."""
        kept = self._trees.get(goal)
        if kept is not None:
            return kept
        if self._reversed is None:
            self._reversed = reversed_matrix(self.costs)
        cols = self.costs.shape[1]
        dist, pred = dijkstra(
            self._reversed,
            directed=True,
            indices=goal[0] * cols + goal[1],
            return_predecessors=True,
        )
        self._trees[goal] = dist, pred
        return dist, pred

    def block(self, cell: Cell) -> None:
        """Remove a cell from the graph (a reservation, a robot in the way).

        In the matrices its out-arcs become infinite: a cell that cannot be left is on no
        path, and a blocked cell is never a start or a goal, so its in-arcs may stay. The
        trees made so far are stale, and the robots sharing them search on their own.
        """
        self.costs[cell] = 0
        self._trees.clear()
        self._shared.clear()
        if self._flat is not None:
            index = self.index(cell)
            self._flat[index] = 0
            self.blocked.append(index)
        row = cell[0] * self.costs.shape[1] + cell[1]
        for matrix in (self._matrix, self._reversed):
            if matrix is not None:
                matrix.data[matrix.indptr[row] : matrix.indptr[row + 1]] = np.inf

    def index(self, cell: Cell) -> int:
        return (cell[0] + 1) * self.width + cell[1] + 1

    def nodes(self, path: Path) -> list[int]:
        """A path's cells as padded flat indices (what a `Guides` keeps)."""
        return [self.index(cell) for cell in path.cells]

    def cell(self, index: int) -> Cell:
        row, col = divmod(index, self.width)
        return row - 1, col - 1

    def path(self, nodes: list[int], cost: int) -> Path:
        return Path([self.cell(p) for p in nodes], cost / TENTHS)


def _chain(pred: dict[int, int], end: int) -> list[int]:
    nodes = [end]
    while (end := pred[end]) >= 0:
        nodes.append(end)
    nodes.reverse()
    return nodes


class _Cloud:
    """One side of a bidirectional search: labels, predecessors, and a queue policy."""

    __slots__ = ("dist", "heap", "open", "pred", "tick", "use_heap")

    def __init__(self, source: int, use_heap: bool) -> None:
        self.dist = {source: 0}
        self.pred = {source: -1}
        self.use_heap = use_heap
        self.heap = [(0, 0, source)]
        self.open = {source: 0}
        self.tick = itertools.count(1)

    def head(self) -> int | None:
        """A lower bound on every open label (None when the cloud is exhausted)."""
        if self.use_heap:
            return self.heap[0][0] if self.heap else None
        return min(self.open.values()) if self.open else None

    def pop(self) -> tuple[int, int] | None:
        """Settle the open node of least label: (label, node), or None when none is left."""
        if self.use_heap:
            while self.heap:
                d, _, u = heapq.heappop(self.heap)
                if d == self.dist[u]:
                    return d, u
            return None
        if not self.open:
            return None
        u = min(self.open, key=self.open.__getitem__)
        return self.open.pop(u), u

    def offer(self, v: int, d: int, via: int) -> None:
        """Label v with d through `via` if that is better than its label."""
        if d < self.dist.get(v, 1 << 60):
            self.dist[v] = d
            self.pred[v] = via
            if self.use_heap:
                heapq.heappush(self.heap, (d, next(self.tick), v))
            else:
                self.open[v] = d


def _one_cloud(g: Graph, start: Cell, goal: Cell, use_heap: bool) -> Path | None:
    """Versions 1 and 2: one cloud from the start; a linear scan of the open nodes or a binary
    heap (ties: oldest entry first) picks the next one."""
    cost, w = g.flat, g.width
    s, t = g.index(start), g.index(goal)
    cloud = _Cloud(s, use_heap)
    while (item := cloud.pop()) is not None:
        d, u = item
        if u == t:
            return g.path(_chain(cloud.pred, t), d)
        for v in (u - w, u + w, u - 1, u + 1):
            c = cost[v]
            if c:
                cloud.offer(v, d + c, u)
    return None


def _bidirectional(
    g: Graph, start: Cell, goal: Cell, use_heap: bool, budget: int = -1
) -> Path | Literal[False] | None:
    """Versions 3 and 4: clouds from start (forward arcs) and goal (reversed arcs), exact stop.
    With a `budget` (nodes settled), False once it is spent."""
    cost, w = g.flat, g.width
    s, t = g.index(start), g.index(goal)
    fwd, bwd = _Cloud(s, use_heap), _Cloud(t, use_heap)
    best = 1 << 60
    meet: tuple[int, int] | None = None  # the arc u → v where the clouds join
    forward = True
    while True:
        hf, hb = fwd.head(), bwd.head()
        if hf is None or hb is None or hf + hb >= best:
            break
        budget -= 1
        if not budget:
            return False
        if forward:
            item = fwd.pop()
            if item is not None:
                d, u = item
                for v in (u - w, u + w, u - 1, u + 1):
                    c = cost[v]
                    if not c:
                        continue
                    fwd.offer(v, d + c, u)
                    db = bwd.dist.get(v)
                    if db is not None and d + c + db < best:
                        best, meet = d + c + db, (u, v)
        else:
            item = bwd.pop()
            if item is not None:
                d, v = item
                c = cost[v]  # every reversed arc out of v is a forward arc into v
                for u in (v - w, v + w, v - 1, v + 1):
                    if not cost[u]:
                        continue
                    bwd.offer(u, d + c, v)
                    df = fwd.dist.get(u)
                    if df is not None and df + c + d < best:
                        best, meet = df + c + d, (u, v)
        forward = not forward
    if meet is None:
        return None
    u, v = meet
    nodes = _chain(fwd.pred, u)
    while v >= 0:
        nodes.append(v)
        v = bwd.pred[v]
    return g.path(nodes, best)


def _astar(g: Graph, start: Cell, goal: Cell) -> Path | None:
    """A*: the cheapest arc of the map times the Manhattan distance never overestimates."""
    cost, w = g.flat, g.width
    s, t = g.index(start), g.index(goal)
    cheapest = int(g.costs[g.costs > 0].min())
    tr, tc = divmod(t, w)
    dist = {s: 0}
    pred = {s: -1}
    tick = itertools.count()
    queue = [(0, 0, 0, s)]
    pop, push = heapq.heappop, heapq.heappush
    while queue:
        _, _, _, u = pop(queue)
        d = dist[u]
        if u == t:
            return g.path(_chain(pred, t), d)
        for v in (u - w, u + w, u - 1, u + 1):
            c = cost[v]
            if c and d + c < dist.get(v, 1 << 60):
                dist[v] = d + c
                pred[v] = u
                vr, vc = divmod(v, w)
                h = cheapest * (abs(vr - tr) + abs(vc - tc))
                push(queue, (d + c + h, h, next(tick), v))
    return None


class Guide(NamedTuple):
    """A distance field to a goal: `costs` of the cells (padded flat indices) within `cap` of
    it, packed over the padded map, and `cap` for every other cell (none is nearer; when the
    field reached every cell that can reach the goal, `NO_WAY`); less `shift` when it serves
    a goal that far from its own (the triangle inequality). It never overestimates. `cells`
    were reached; `at_cap` are those reached at exactly `cap`."""

    costs: memoryview  # int32
    cap: int
    cells: int
    at_cap: frozenset[int] = frozenset()
    shift: int = 0

    def reached(self, index: int) -> bool:
        """Whether the field reached the cell (padded flat index)."""
        cost = self.costs[index]
        return cost < self.cap or (cost == self.cap and index in self.at_cap)

    def closed(self) -> Guide:
        """The same field once it holds every cell that can reach the goal: the others read
        `NO_WAY`."""
        costs = np.frombuffer(self.costs, dtype=np.int32).copy()
        outside = costs == self.cap
        outside[list(self.at_cap)] = False
        costs[outside] = NO_WAY
        return self._replace(costs=costs.data, cap=NO_WAY)


#: A guide's cost at the cells that cannot reach its goal at all (a cost in tenths is far
#: below it: 10⁷ at 10⁶ cells).
NO_WAY = (1 << 31) - 1


def _guided(g: Graph, start: Cell, goal: Cell, guide: Guide) -> Path | Literal[False] | None:
    """A* on a guide, consistent (see the module's docstring): each node settles once.
    Among equal estimates the deeper node goes first, then the lower index. False once it
    settled more than `GUIDE_BUDGET` times the cells the guide foresees."""
    cost, w = g.flat, g.width
    s, t = g.index(start), g.index(goal)
    near, shift = guide.costs, guide.shift
    dist = {s: 0}
    pred = {s: -1}
    h0 = max(near[s] - shift, 0)
    if h0 >= NO_WAY - shift:
        return None  # the goal's guide reached every cell that can reach it, not this one
    left = GUIDE_BUDGET * (h0 // INTERIOR_ARC + 100)
    queue = [(h0, h0, s)]
    pop, push = heapq.heappop, heapq.heappush
    while queue:
        f, h, u = pop(queue)
        d = dist[u]
        if f != d + h:
            continue  # a label since improved
        if u == t:
            return g.path(_chain(pred, t), d)
        left -= 1
        if not left:
            return False
        for v in (u - w, u + w, u - 1, u + 1):
            c = cost[v]
            if c and d + c < dist.get(v, 1 << 60):
                hv = near[v] - shift
                if hv < 0:
                    hv = 0
                elif hv >= NO_WAY - shift:
                    continue  # no way from there
                dist[v] = d + c
                pred[v] = u
                push(queue, (d + c + hv, hv, v))
    return None


# --- scipy ------------------------------------------------------------------------------


@lru_cache(maxsize=8)
def _neighbour_table(rows: int, cols: int) -> np.ndarray:
    """Each cell's up, left, right and down neighbour index (read-only, per map shape)."""
    offsets = np.array([-cols, -1, 1, cols], dtype=np.int32)
    table = np.arange(rows * cols, dtype=np.int32)[:, None] + offsets
    table.setflags(write=False)
    return table


@lru_cache(maxsize=4)
def _reversed_layout(rows: int, cols: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Four arc slots per cell, to its up, left, right and down neighbour (a cell off the
    map: the cell itself): the slots' heads, the row pointer, and which slots lie inside."""
    n = rows * cols
    heads = _neighbour_table(rows, cols).copy()
    r, c = np.divmod(np.arange(n), cols)
    inside = np.stack([r > 0, c > 0, c < cols - 1, r < rows - 1], axis=1)
    heads[~inside] = np.broadcast_to(np.arange(n, dtype=np.int32)[:, None], (n, 4))[~inside]
    for array_ in (heads, inside):
        array_.setflags(write=False)
    return heads.ravel(), np.arange(0, 4 * n + 1, 4, dtype=np.int32), inside.ravel()


def reversed_weights(costs: np.ndarray, cells: np.ndarray | None = None) -> np.ndarray:
    """The reversed graph's arc weights (`reversed_field` reads them), four slots per cell:
    from v to each neighbour u, what entering v costs, ∞ where v or u is not a node. With
    `cells` (flat indices), only those cells' slots, (len(cells), 4)."""
    rows, cols = costs.shape
    heads, _, inside = _reversed_layout(rows, cols)
    flat = costs.ravel()
    if cells is None:
        cells = np.arange(flat.size)
    slots = (cells[:, None] * 4 + np.arange(4)).ravel()
    weights = np.repeat(flat[cells].astype(np.float64), 4)
    weights[~(inside[slots] & (weights > 0) & (flat[heads[slots]] > 0))] = np.inf
    return weights.reshape(-1, 4)


def reversed_field(weights: np.ndarray, shape: tuple[int, int], goal: Cell, cap: int) -> Guide:
    """Every cell's least cost to `goal` in tenths, for the cells within `cap` of it, on the
    reversed graph `weights` describes: scipy's Dijkstra from the goal, stopped at `cap`, so
    it works through those cells only. Packed over the padded map (`cap` elsewhere): a search
    reads a cell's cost by its index, and making the field costs no Python per cell."""
    rows, cols = shape
    heads, pointers, _ = _reversed_layout(rows, cols)
    matrix = csr_array((weights.ravel(), heads, pointers), shape=(rows * cols, rows * cols))
    # one source as a list of one, min_only: scipy's quicker way to the same distances
    dist = dijkstra(
        matrix, directed=True, indices=[goal[0] * cols + goal[1]], limit=cap, min_only=True
    )
    reached = np.flatnonzero(np.isfinite(dist))
    values = np.rint(dist[reached]).astype(np.int32)
    padded = reached + cols + 3 + 2 * (reached // cols)
    costs = np.full((rows + 2) * (cols + 2), cap, dtype=np.int32)
    costs[padded] = values
    at_cap = frozenset(padded[values == cap].tolist())  # unlike the rest at the cap: reached
    return Guide(costs.data, cap, len(reached), at_cap)


def csgraph_matrix(costs: np.ndarray) -> csr_array:
    """The directed graph as a CSR matrix over all cells (absent cells have no arcs).

    Arcs are laid out row by row in neighbour order up, left, right, down, which is
    ascending column order, so the matrix is canonical without a sort.
    """
    rows, cols = costs.shape
    n = rows * cols
    node = costs > 0
    exists = np.zeros((rows, cols, 4), dtype=bool)
    exists[1:, :, 0] = node[1:] & node[:-1]
    exists[:, 1:, 1] = node[:, 1:] & node[:, :-1]
    exists[:, :-1, 2] = node[:, :-1] & node[:, 1:]
    exists[:-1, :, 3] = node[:-1] & node[1:]
    targets = _neighbour_table(rows, cols)[exists.reshape(n, 4)]
    indptr = np.zeros(n + 1, dtype=np.int32)
    np.cumsum(exists.sum(axis=2).ravel(), out=indptr[1:])
    data = costs.ravel()[targets].astype(np.float64)
    return csr_array((data, targets, indptr), shape=(n, n))


def reversed_matrix(costs: np.ndarray) -> csr_array:
    """The graph with every arc turned round, as a CSR matrix: the same pairs of adjacent
    nodes, each arc weighing what entering the cell it leaves costs, so a way from a goal
    to a cell here costs what the way from that cell to the goal costs on the graph."""
    forward = csgraph_matrix(costs)
    data = np.repeat(costs.ravel().astype(np.float64), np.diff(forward.indptr))
    return csr_array((data, forward.indices, forward.indptr), shape=forward.shape)


def _csgraph(g: Graph, start: Cell, goal: Cell) -> Path | None:
    """scipy.sparse.csgraph.dijkstra from the goal on the reversed arcs (`Graph.tree`), the
    path read along the next cells: the robots heading for one goal share one search."""
    cols = g.costs.shape[1]
    s, t = start[0] * cols + start[1], goal[0] * cols + goal[1]
    dist, ahead = g.tree(goal)
    if not np.isfinite(dist[s]):
        return None
    nodes = [s]
    while nodes[-1] != t:
        nodes.append(ahead.item(nodes[-1]))
    return Path([divmod(p, cols) for p in nodes], round(float(dist[s])) / TENTHS)


Planner = Callable[[Graph, Cell, Cell], "Path | None"]

PLANNERS: dict[str, Planner] = {
    "scan": lambda g, s, t: _one_cloud(g, s, t, use_heap=False),
    "heap": lambda g, s, t: _one_cloud(g, s, t, use_heap=True),
    "bidir-scan": lambda c, s, t: _bidirectional(c, s, t, use_heap=False) or None,
    "bidir-heap": lambda c, s, t: _bidirectional(c, s, t, use_heap=True) or None,
    "astar": _astar,
    "csgraph": _csgraph,
}
