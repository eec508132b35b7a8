"""The observers' exploration rules of SPEC §4.1–4.3: C, NC and EB.

C and NC pick a frontier target per observer (`frontier_targets`), then every observer takes
the first cell of its path in turn, with reservations (`observer_moves`): each plans its path
before anyone reserves (`first_paths`), and plans again, around the earlier reservations,
only when that path enters one (`settle`) — a shortest path around them either way, as SPEC
§4.2 step 5 asks, and one an auction peer can plan on its own at once. EB moves each
observer to its adjacent cell of least potential (`brute_moves`).
"""

from __future__ import annotations

import numpy as np

from base.grid import ADJACENT, OBSTACLE, UNKNOWN, Cell, adjacent, inside
from coordinator.planning import Graph, Path, search

#: A frontier cell has at most this many unknown cells in its SV (SPEC §4.2), so U ≤ 1.
MAX_UNKNOWN = 5


class Auction:
    """C's (or NC's) assignment as rounds of bids, for one step (SPEC §4.2 step 4).

    V is the squared distance in cells over r² + c² of the map `shape`; `frontier` is an
    (F, 2) array of frontier cells, `unknown_count` their unknown SV cells, and `squared`
    (observers × F) each observer's squared distances to them (`squared_distances`: an
    observer's row is its bid, in auction mode). In each round every observer without a target
    bids its best U − αV (`bids`: ties go to the frontier cell first in row order); the best bid
    wins (ties to the observer first in the team's order), and `award` shrinks U around the
    winner's cell (`rounds`). NC is C with U ≡ 0. The coordinator and every auction peer run
    the same rounds on the same rows, so they reach the same targets.
    """

    def __init__(
        self,
        frontier: np.ndarray,
        unknown_count: np.ndarray,
        squared: np.ndarray,
        shape: tuple[int, int],
        *,
        alpha: float,
        collaborative: bool,
    ) -> None:
        self.frontier = frontier
        self.cells = frontier.astype(np.float64)
        self.norm = float(shape[0] ** 2 + shape[1] ** 2)  # V ≤ 1
        self.cost = np.asarray(squared, dtype=np.float64).reshape(-1, len(frontier)) / self.norm
        self.alpha = alpha
        self.utility: np.ndarray | None = None
        if collaborative:
            self.utility = np.minimum(unknown_count, MAX_UNKNOWN) / MAX_UNKNOWN

    def bids(self, observers: list[int]) -> dict[int, tuple[float, int]]:
        """Each of `observers`' best (U − αV, frontier index) this round, all in one array
        (per observer, a round of 20 cost 20 calls' overhead)."""
        rows = self.cost[observers]
        score = -rows if self.utility is None else self.utility - self.alpha * rows
        best = score.argmax(axis=1)
        values = score[np.arange(len(observers)), best].tolist()
        return {o: (v, f) for o, v, f in zip(observers, values, best.tolist(), strict=True)}

    def award(self, f: int) -> Cell:
        """Frontier cell `f` is someone's target: shrink U around it; the cell."""
        if self.utility is not None:
            dr = self.cells[:, 0] - self.cells[f, 0]  # two columns: the same values as a sum
            dc = self.cells[:, 1] - self.cells[f, 1]  # over an axis of two, sooner
            self.utility = self.utility * (dr * dr + dc * dc) / self.norm
        return int(self.frontier[f, 0]), int(self.frontier[f, 1])

    def rounds(self, bidders: list[int]) -> tuple[list[Cell | None], list[int]]:
        """Every round among `bidders` (team indices; the others get nothing): each one's
        target and the round it won it in (None and −1 for the rest)."""
        targets: list[Cell | None] = [None] * len(self.cost)
        won = [-1] * len(self.cost)
        waiting = sorted(set(bidders))
        round_ = 0
        while waiting:
            bids = self.bids(waiting)
            o = winner(bids)
            targets[o], won[o] = self.award(bids[o][1]), round_
            waiting.remove(o)
            round_ += 1
        return targets, won


def squared_distances(observers: list[Cell], frontier: np.ndarray) -> np.ndarray:
    """Each observer's squared distance in cells to each frontier cell (observers × F)."""
    positions = np.asarray(observers, dtype=np.int64).reshape(-1, 2)
    cells = np.asarray(frontier, dtype=np.int64)
    rows = cells[None, :, 0] - positions[:, :1]
    cols = cells[None, :, 1] - positions[:, 1:]
    return rows * rows + cols * cols


def winner(bids: dict[int, tuple[float, int]]) -> int:
    """The round's winner among observer index → (value, frontier index): the best value,
    ties to the observer first in the team's order (every peer applies the same rule)."""
    return min(bids, key=lambda o: (-bids[o][0], o))


def frontier_targets(
    frontier: np.ndarray,
    unknown_count: np.ndarray,
    observers: list[Cell],
    shape: tuple[int, int],
    *,
    alpha: float,
    collaborative: bool,
) -> list[Cell | None]:
    """Assign every observer a frontier cell by the greedy rule of C (or NC): the auction's
    rounds in one loop. Ties go to the lower observer, then to the frontier cell first in row
    order."""
    if len(frontier) == 0:
        return [None] * len(observers)
    squared = squared_distances(observers, frontier)
    auction = Auction(
        frontier, unknown_count, squared, shape, alpha=alpha, collaborative=collaborative
    )
    return auction.rounds(list(range(len(observers))))[0]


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
    return settle_moves(
        graph,
        observers,
        targets,
        first_paths(graph, observers, targets, method=method),
        list(range(len(observers))),
        others,
        method=method,
    )


def first_paths(
    graph: Graph, observers: list[Cell], targets: list[Cell | None], *, method: str
) -> list[Path | None]:
    """Every observer's path to its target before anyone has reserved a cell: what each
    plans at once, on its own (`settle`)."""
    aim(graph, observers, targets)
    return [
        None if target is None else search(graph, cell, target, method=method, who=who)
        for who, (cell, target) in enumerate(zip(observers, targets, strict=True))
    ]


def aim(graph: Graph, observers: list[Cell], targets: list[Cell | None]) -> None:
    """Tell the graph (and through it its guides, if any) this step's targets, before the
    first search (`Graph.aim`)."""
    graph.aim(observers, targets)


def settle_moves(
    graph: Graph,
    observers: list[Cell],
    targets: list[Cell | None],
    first: list[Path | None],
    order: list[int],
    others: list[Cell],
    *,
    method: str,
) -> tuple[list[Cell], list[Path | None]]:
    """The observers' moves in `order`, each from its `first` path (`settle`)."""
    occupied = {*observers, *others}
    moves = list(observers)
    paths: list[Path | None] = [None] * len(observers)
    for who in order:
        moves[who], paths[who] = settle(
            graph, observers[who], targets[who], first[who], occupied, method=method, who=who
        )
    return moves, paths


def crosses(graph: Graph, path: Path | None) -> bool:
    """Whether a path planned before this step's reservations enters a cell one of them
    has blocked since (a blocked cell is no node)."""
    return path is not None and any(graph.costs[cell] == 0 for cell in path.cells[1:])


def settle(
    graph: Graph,
    cell: Cell,
    target: Cell | None,
    first: Path | None,
    occupied: set[Cell],
    *,
    method: str,
    who: int | None = None,
) -> tuple[Cell, Path | None]:
    """One observer's turn in step 5 (`who`: its index in the team), from the path it
    planned before any reservation (`first`): that path stands unless it enters a cell an
    earlier observer has reserved since — then it is planned again, around the
    reservations (SPEC §4.2 step 5: reserved cells are obstacles). Either way it is a
    shortest path around them. The next cell, or the observer's own when the next one is
    `occupied` (a robot, or a reservation); a move reserves its cell: blocked in `graph`,
    added to `occupied`."""
    path = first
    if target is not None and crosses(graph, first):
        path = search(graph, cell, target, method=method, who=who, keep=True)
    return step_of(graph, cell, path, occupied), path


def step_of(graph: Graph, cell: Cell, path: Path | None, occupied: set[Cell]) -> Cell:
    """The path's next cell, reserved, or the observer's own cell when that one is taken."""
    step = cell if path is None else path.next_cell
    if step != cell and step not in occupied:
        reserve(graph, occupied, step)
        return step
    return cell


def reserve(graph: Graph, occupied: set[Cell], cell: Cell) -> None:
    """An observer's next cell, taken: no later observer plans through it or into it."""
    graph.block(cell)
    occupied.add(cell)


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
    choice, lasting = brute_choice(potential, known, observers, forbidden, penalty=penalty)
    return brute_turns(observers, [ranking(choice, cell) for cell in observers]), lasting


def brute_choice(
    potential: np.ndarray,
    known: np.ndarray,
    observers: list[Cell],
    forbidden: list[Cell],
    *,
    penalty: float,
) -> tuple[np.ndarray, np.ndarray]:
    """EB's two maps for a step: the one the observers choose on (before any has chosen), and
    the potential P afterwards."""
    lasting = potential.copy()
    lasting[known == OBSTACLE] = np.inf
    choice = lasting.copy()
    choice[known == UNKNOWN] = np.inf
    for cell in (*forbidden, *observers):
        choice[cell] = np.inf
    for cell in observers:
        lasting[cell] += penalty
    return choice, lasting


def ranking(choice: np.ndarray, cell: Cell) -> list[Cell]:
    """An observer's EB preferences: the adjacent cells it may enter, least potential first
    (ties in `ADJACENT`'s order). In auction mode it is the observer's bid."""
    open_ = [n for n in adjacent(choice.shape, cell) if np.isfinite(choice[n])]
    return sorted(open_, key=lambda n: float(choice[n]))


def brute_turns(observers: list[Cell], rankings: list[list[Cell]]) -> list[Cell]:
    """EB's turns, in the team's order: each observer takes the first cell of its `ranking`
    no earlier one has taken, or stays (the paper's cells set to ∞ as they are chosen)."""
    taken: set[Cell] = set()
    moves = []
    for cell, ranked in zip(observers, rankings, strict=True):
        move = next((c for c in ranked if c not in taken), cell)
        taken.add(move)
        moves.append(move)
    return moves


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
