"""The observers' exploration rules of SPEC §4.1–4.3: C, NC and EB.

C and NC pick a frontier target per observer (`frontier_targets`), then every observer takes
the first cell of its path in turn, with reservations (`observer_moves`). EB moves each
observer to its adjacent cell of least potential (`brute_moves`).
"""

from __future__ import annotations

import numpy as np

from coordinator.planning import Graph, Path, search
from seeingeye.grid import ADJACENT, OBSTACLE, UNKNOWN, Cell, inside

#: A frontier cell has at most this many unknown cells in its SV (SPEC §4.2), so U ≤ 1.
MAX_UNKNOWN = 5


def frontier_targets(
    frontier: np.ndarray,
    unknown_count: np.ndarray,
    observers: list[Cell],
    shape: tuple[int, int],
    *,
    alpha: float,
    collaborative: bool,
) -> list[Cell | None]:
    """Assign every observer a frontier cell by the greedy rule of C (or NC).

    V is the squared distance in cells over r² + c² of the map `shape`. `frontier` is an
    (F, 2) array of frontier cells, `unknown_count` their unknown SV cells.
    C repeatedly gives the (frontier cell, unassigned observer) pair of largest U − αV its
    target and shrinks U around it; NC is C with U ≡ 0, so each observer takes the cell of
    least V. Ties go to the lower observer, then to the frontier cell first in row order.
    """
    if len(frontier) == 0:
        return [None] * len(observers)
    positions = np.asarray(observers, dtype=np.float64).reshape(-1, 2)
    cells = frontier.astype(np.float64)
    norm = float(shape[0] ** 2 + shape[1] ** 2)  # V ≤ 1
    cost = ((positions[:, None, :] - cells[None, :, :]) ** 2).sum(axis=2) / norm
    if collaborative:
        utility = np.minimum(unknown_count, MAX_UNKNOWN) / MAX_UNKNOWN
        score = utility[None, :] - alpha * cost
    else:
        utility = None
        score = -cost
    targets: list[Cell | None] = [None] * len(observers)
    waiting = np.ones(len(observers), dtype=bool)
    for _ in observers:
        best = np.where(waiting[:, None], score, -np.inf)
        o, f = divmod(int(np.argmax(best)), score.shape[1])
        targets[o] = (int(frontier[f, 0]), int(frontier[f, 1]))
        waiting[o] = False
        if utility is not None:
            utility = utility * ((cells - cells[f]) ** 2).sum(axis=1) / norm
            score = utility[None, :] - alpha * cost
    return targets


def observer_moves(
    graph: Graph,
    observers: list[Cell],
    targets: list[Cell | None],
    others: list[Cell],
    *,
    method: str,
) -> tuple[list[Cell], list[Path | None]]:
    """Step 5 of C: each observer in turn takes the first cell of its path, or stays.

    `graph` holds the observer arc costs with the goal (and, under the paper's rules, the
    actor's cell) blocked; the robots' own cells stay passable while planning. A next cell
    held by a robot (`others` are robots planned elsewhere, such as the actor) makes the
    observer stay; a move reserves its next cell, blocking it in `graph` itself.
    """
    occupied = {*observers, *others}
    moves: list[Cell] = []
    paths: list[Path | None] = []
    for cell, target in zip(observers, targets, strict=True):
        path = None if target is None else search(graph, cell, target, method=method)
        paths.append(path)
        step = cell if path is None else path.next_cell
        if step != cell and step not in occupied:
            graph.block(step)
            occupied.add(step)
            moves.append(step)
        else:
            moves.append(cell)
    return moves, paths


def brute_moves(
    potential: np.ndarray,
    known: np.ndarray,
    observers: list[Cell],
    forbidden: list[Cell],
    *,
    penalty: float,
) -> tuple[list[Cell], np.ndarray]:
    """EB: each observer moves to its adjacent cell of least potential; returns moves and new P.

    Obstacles weigh ∞. While choosing, the observers' cells, the cells already chosen, the
    `forbidden` cells (actor, goal) and unknown cells weigh ∞ too; afterwards only the
    penalty on each observer's current cell remains (the paper's tmp / restore dance).
    """
    lasting = potential.copy()
    lasting[known == OBSTACLE] = np.inf
    choice = lasting.copy()
    choice[known == UNKNOWN] = np.inf
    for cell in (*forbidden, *observers):
        choice[cell] = np.inf
    moves: list[Cell] = []
    for r, c in observers:
        best, best_value = (r, c), np.inf
        for dr, dc in ADJACENT:
            n = (r + dr, c + dc)
            if inside(choice.shape, n) and choice[n] < best_value:
                best, best_value = n, choice[n]
        choice[best] = np.inf
        moves.append(best)
    for cell in observers:
        lasting[cell] += penalty
    return moves, lasting


def give_way(
    known: np.ndarray,
    observers: list[Cell],
    moves: list[Cell],
    route: list[Cell],
    held: list[Cell],
) -> list[Cell]:
    """Beyond the paper: an observer that stays on the actor's route steps out of it.

    It takes the first explored free adjacent cell off the route that no robot holds or has
    reserved; failing that, the next cell of the route towards the goal (never the goal), so
    it leads the actor out of a corridor. `held` are the actor's cell and the goal.
    """
    on_route = set(route)
    later = {cell: route[i + 1] for i, cell in enumerate(route[:-2])}
    taken = {*observers, *moves, *held}
    result = list(moves)
    for i, (cell, move) in enumerate(zip(observers, moves, strict=True)):
        if move != cell or cell not in on_route:
            continue
        for dr, dc in ADJACENT:
            n = (cell[0] + dr, cell[1] + dc)
            if inside(known.shape, n) and known[n] == 0 and n not in on_route | taken:
                break
        else:
            n = later.get(cell, cell)
            if n in taken:
                n = cell
        result[i] = n
        taken.add(n)
    return result
