"""The blind actor's policies of SPEC §4.6: NMA waits for a route, MA heads for the goal's cloud."""

from __future__ import annotations

from collections import deque
from functools import lru_cache

import numpy as np
from scipy.ndimage import label

from base.grid import ADJACENT, Cell
from base.policy import POLICIES
from coordinator.planning import Graph, Path, search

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
