"""The blind actor's policies: NMA waits for a route, MA heads for the goal's cloud (SPEC §4.6);
beyond the paper, OA follows an optimistic route, unknown cells taken as free."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from functools import cache, lru_cache

import numpy as np
from scipy.ndimage import label

from base.grid import ADJACENT, FREE, OBSTACLE, UNKNOWN, Cell, frontier_mask, inside
from base.policy import POLICIES
from coordinator.planning import INTERIOR_ARC, Graph, Path, search

#: OA's route: an unknown cell costs this many tenths to enter, an explored one INTERIOR_ARC.
UNKNOWN_ARC = 20

_FOUR_CONNECTED = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]])


@lru_cache(maxsize=64)
def cloud_rank(shape: tuple[int, int], goal: Cell) -> np.ndarray:
    """Each cell's place in the FIFO cloud grown around the goal (the goal is 0).

    The cloud grows through every cell, obstacles and unknown ones too; a dequeued cell
    enqueues its adjacent cells (ADJACENT order) that were never in the queue.
    """
    rows, cols = shape
    rank = np.full(shape, -1, dtype=np.int64)
    rank[goal] = 0
    queue = deque([goal])
    order = 1
    while queue:
        r, c = queue.popleft()
        for dr, dc in ADJACENT:
            n = (r + dr, c + dc)
            if 0 <= n[0] < rows and 0 <= n[1] < cols and rank[n] < 0:
                rank[n] = order
                order += 1
                queue.append(n)
    rank.setflags(write=False)
    return rank


def actor_move(
    graph: Graph,
    actor: Cell,
    goal: Cell,
    *,
    policy: str,
    method: str,
    avoid: np.ndarray | None = None,
) -> tuple[Cell | None, Path | None]:
    """The actor's destination and path this step (both None: it waits).

    `graph` holds the actor arc costs with every other robot's current and next cell blocked.
    NMA goes only for the goal. MA goes for the goal when a route exists, else for the first
    cell of the goal's cloud that is explored, free and reachable from the actor (reading:
    an explored cell behind a wall would leave the actor waiting for nothing).

    `avoid` marks cells the actor should keep off while it has no route (the observers'
    paths): it never waits on one, and one standing on such a cell steps aside, NMA too.
    """
    if policy not in POLICIES:
        raise ValueError(f"actor policy must be one of {POLICIES}, not {policy!r}")
    passable = graph.costs > 0
    if not passable[actor]:
        return None, None
    components, _ = label(passable, structure=_FOUR_CONNECTED)
    mine = components == components[actor]
    if mine[goal]:
        destination = goal
    else:
        in_the_way = avoid is not None and bool(avoid[actor])
        if policy == "NMA" and not in_the_way:
            return None, None
        if avoid is not None:
            mine &= ~avoid
        if not mine.any():
            return None, None
        rank = np.where(mine, cloud_rank(passable.shape, goal), np.iinfo(np.int64).max)
        destination = divmod(int(rank.argmin()), passable.shape[1])
    path = search(graph, actor, destination, method=method)
    return destination, path


def optimistic_graph(known: np.ndarray, blocked: list[Cell]) -> Graph:
    """The actor's graph with unknown cells taken as free (D* Lite's optimism), though
    dearer: an explored free cell costs one cell to enter, an unknown one UNKNOWN_ARC
    tenths (the actor keeps to what is seen unless the unseen way is much shorter);
    `blocked` cells are removed."""
    costs = np.where(known == UNKNOWN, UNKNOWN_ARC, INTERIOR_ARC)
    graph = Graph(np.where(known == OBSTACLE, 0, costs))
    for cell in blocked:
        graph.block(cell)
    return graph


def optimistic_route(known: np.ndarray, actor: Cell, goal: Cell, *, method: str) -> Path | None:
    """OA's route: over every cell not known to be an obstacle, unknown cells taken as free,
    planned afresh every step (keeping last step's route, or making its cells cheaper,
    measured worse: docs/experiments.md)."""
    return search(optimistic_graph(known, []), actor, goal, method=method)


def optimistic_move(
    known: np.ndarray,
    actor: Cell,
    goal: Cell,
    observers: list[Cell],
    moves: list[Cell],
    route: Path | None,
    *,
    method: str,
    avoid: np.ndarray | None = None,
    ahead: np.ndarray | None = None,
) -> tuple[Cell | None, Path | None, Cell]:
    """OA: the actor's destination, its optimistic route and its next cell this step.

    `route` is `optimistic_route`'s; when a robot holds its next cell, the actor plans
    around the observers' current and next cells. The actor is blind: it takes the route's
    first cell only when that cell is explored and free, and not one an observer is about
    to walk through (`ahead`: one backing out of a dead end passes first). Nor does it cork:
    it does not step onto a cell that would cut every observer off from the cells that see
    its route's first unknown cell, or shut an observer in (cut it off from every frontier
    cell, as in a dead end it followed the observer into). Standing on such a cell, it walks
    the shortest way over explored free cells to the nearest one where it corks nothing
    (among the RETREAT nearest; with none there, it walks on along its route, out of the
    corridor). Otherwise it waits, unless it stands on a cell to `avoid` (an observer's
    path): then it steps onto an explored free adjacent cell off those paths, as MA and NMA do."""
    graph = optimistic_graph(known, [*observers, *moves])
    if not graph.costs[actor]:
        return None, None, actor
    if route is not None and len(route.cells) > 1 and not graph.costs[route.next_cell]:
        route = search(graph, actor, goal, method=method)  # a robot in the way: around it
    shuts = cache(_shuts_in(known, observers, goal))
    if shuts(actor):  # an observer it shuts in from every frontier cell goes first
        way_out = _uncorked(known, graph, actor, shuts)
        if way_out is not None:
            return goal, route, way_out
    if route is None:
        return None, None, _aside(known, graph, actor, avoid) or actor
    unseen = next((c for c in route.cells if known[c] != FREE), None)
    lookout = None
    if unseen is not None:
        lookout = np.zeros(known.shape, dtype=bool)
        r, c = unseen
        lookout[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2] = True
        lookout &= known == FREE
        lookout[goal] = False
    lookout_corks = _corks(known, observers, lookout, goal)

    @cache
    def corks(cell: Cell) -> bool:
        return lookout_corks(cell) or shuts(cell)

    step = route.next_cell
    open_step = known[step] == FREE and not (ahead is not None and bool(ahead[step]))
    if open_step and not corks(step):
        return goal, route, step
    if corks(actor):
        way_out = _uncorked(known, graph, actor, corks)
        if way_out is not None:
            return goal, route, way_out
        if open_step:
            return goal, route, step  # no way out near: walk on, out of the corridor
    return goal, route, _aside(known, graph, actor, avoid) or actor


#: How many explored cells a corking actor looks through for one where it corks nothing.
RETREAT = 32


def _uncorked(
    known: np.ndarray, graph: Graph, actor: Cell, corks: Callable[[Cell], bool]
) -> Cell | None:
    """The first step of the shortest walk over explored free cells to the nearest cell where
    the actor corks nothing, among the RETREAT nearest (None: none there). In a dead-end
    corridor one cell wide that is a walk back out, cells before the mouth corking too."""
    queue = deque((n, n) for n in _adjacent_free(known, graph, actor))
    seen = {actor, *(n for n, _ in queue)}
    looked = 0
    while queue and looked < RETREAT:
        cell, step = queue.popleft()
        looked += 1
        if not corks(cell):
            return step
        for n in _adjacent_free(known, graph, cell):
            if n not in seen:
                seen.add(n)
                queue.append((n, step))
    return None


def _adjacent_free(known: np.ndarray, graph: Graph, cell: Cell) -> list[Cell]:
    """The explored free cells next to `cell` that no robot holds or takes this step."""
    out = []
    for dr, dc in ADJACENT:
        n = (cell[0] + dr, cell[1] + dc)
        if inside(known.shape, n) and known[n] == FREE and graph.costs[n]:
            out.append(n)
    return out


def _aside(known: np.ndarray, graph: Graph, actor: Cell, avoid: np.ndarray | None) -> Cell | None:
    """Where an actor standing on an observer's path steps to (None: it is not in the way,
    or has nowhere to go)."""
    if avoid is None or not avoid[actor]:
        return None
    return next((n for n in _adjacent_free(known, graph, actor) if not avoid[n]), None)


def _observer_floor(known: np.ndarray, goal: Cell) -> np.ndarray:
    """The cells observers walk on: explored free ones, never the goal (it is the actor's)."""
    free = known == FREE
    free[goal] = False
    return free


def _pieces(floor: np.ndarray, blocked: Cell | None) -> np.ndarray:
    """The 4-connected pieces of `floor` with the `blocked` cell (the actor's) taken out."""
    passable = floor.copy()
    if blocked is not None:
        passable[blocked] = False
    return label(passable, structure=_FOUR_CONNECTED)[0]


def _shuts_in(known: np.ndarray, observers: list[Cell], goal: Cell) -> Callable[[Cell], bool]:
    """Whether the actor standing on a cell would shut some observer in: cut it off from
    every frontier cell over the observers' floor, when it is not cut off with the actor
    out of the way (an observer gone into a dead end, the actor come in after it)."""
    free = _observer_floor(known, goal)
    frontier = frontier_mask(known) & free
    if not observers or not frontier.any():
        return lambda _cell: False

    def out(blocked: Cell | None) -> set[Cell]:
        labels = _pieces(free, blocked)
        open_ = set(np.unique(labels[frontier]).tolist()) - {0}
        return {o for o in observers if labels[o] in open_}

    free_anyway = out(None)
    if not free_anyway:
        return lambda _cell: False
    return lambda cell: not free_anyway <= out(cell)


def _corks(
    known: np.ndarray, observers: list[Cell], lookout: np.ndarray | None, goal: Cell
) -> Callable[[Cell], bool]:
    """Whether the actor standing on a cell would cut every observer off from the `lookout`
    cells (those that see the route's first unknown cell), when they are not cut off
    already with the actor out of the way."""
    if lookout is None or not observers or not lookout.any():
        return lambda _cell: False
    free = _observer_floor(known, goal)

    def reach(blocked: Cell | None) -> bool:
        labels = _pieces(free, blocked)
        mine = {int(labels[o]) for o in observers} - {0}
        return bool(np.isin(labels[lookout], list(mine)).any())

    if not reach(None):
        return lambda _cell: False
    return lambda cell: not reach(cell)
