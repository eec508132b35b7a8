"""One robot's share of a step's plan in auction mode: `plan_step` spread over the peers.

The same pure functions `plan_step` composes, in an order that needs as few message hops as
the rules allow — two in a step, where the paper's rounds and turns would take one per
observer each:

1. **Sealed bids, all rounds in one message.** Every observer offers its own row (`Offer`):
   C / NC its squared distance to every frontier cell (V's numerator), CP its path costs to
   every cluster or viewpoint (or, while last step's targets stand, to its own), EB its
   adjacent cells by potential. Once it holds every live observer's row, each peer runs the
   same rule on the same rows: C's rounds (`Auction.rounds`: the best U − αV, ties to the
   observer first in the team's order, the utility discount), CP's assignment and leader rule,
   EB's turns. So each learns every target without planning for anyone.
2. **First claims, all at once.** Every observer plans its own path to its target before any
   reservation and claims it (`Claim`: target, round won, path). Then every peer settles the
   moves by the same rule, in the team's order (CP: the leader rule's): a claimed path stands
   unless it enters a cell an earlier observer's move took — then that observer alone plans
   again around the moves before it and says so (`settle`), and the peers wait for just that
   (`exploration.settle`, which the coordinator applies too). A move is the path's next cell,
   or the robot's own cell when that one is a robot's or taken. So a step costs a chain of
   messages only where paths cross, not one hop per observer. A claim that claims a round an
   earlier one already won (two peers that saw different rows) loses its target.
3. **The actor last:** once every claim is in, `actor_phase` (give-way, the actor's move).

A robot whose row or claim never comes is out of the step: a peer missing an earlier claim
stays put (every robot's current cell is closed to the others, so staying never collides),
neither gives way nor, as the actor, moves.

What travels between the peers is the `Exchange`'s business (`agents.peer`: the bus).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from itertools import pairwise
from typing import Protocol

import numpy as np

from base.grid import Cell, adjacent, inside
from base.policy import Policy
from coordinator.algorithm import Observers, exploration
from coordinator.cp import (
    Row,
    choose,
    clusters,
    committed,
    first_path,
    path_costs,
    row,
    worths,
)
from coordinator.exploration import (
    Auction,
    aim,
    brute_turns,
    crosses,
    ranking,
    squared_distances,
    step_of,
)
from coordinator.planning import Graph, Path, search
from coordinator.step import (
    CpGround,
    Frontier,
    StepPlan,
    Team,
    actor_phase,
    actor_route,
    frontier_of,
    tour_choice,
)
from coordinator.tours import tour_row

#: A CP row's "no way there", on the wire (a message's numbers are finite).
_NO_WAY = 1e9


@dataclass(frozen=True)
class Offer:
    """An observer's sealed bid for the step: a row of values and the cells they are for
    (C / NC: none, the frontier's order, which `key` names)."""

    cells: list[Cell]
    values: np.ndarray  # float64
    key: int = 0


@dataclass(frozen=True)
class Claim:
    """An observer's first claim: its target, the round it won it in (−1: none) and its path
    to it, planned before any reservation (empty: none)."""

    target: Cell | None = None
    won: int = -1
    path: list[Cell] = field(default_factory=list)


class Exchange(Protocol):
    """What a peer's planning says to the others and hears from them, robots by team index."""

    def offer(self, offer: Offer) -> None:
        """Make our sealed bid."""

    def offers(self, others: list[int]) -> dict[int, Offer]:
        """The others' bids, once in or given up on: a robot missing from the answer is out
        of the step's auction."""
        ...

    def claim(self, claim: Claim) -> None:
        """Make our first claim."""

    def claim_of(self, robot: int) -> Claim | None:
        """An observer's first claim, once in (None: gone, or silent past the bound)."""
        ...

    def settle(self, path: list[Cell]) -> None:
        """Our path planned again around the earlier moves (empty: none), our first one having
        crossed one."""

    def settled(self, robot: int) -> list[Cell] | None:
        """An observer's path planned again, once in (None: gone or silent)."""
        ...

    def done(self) -> None:
        """Our part of the step is made: we hold what we needed of every peer."""

    def conflict(self, round_: int) -> None:
        """We won a round an earlier robot had already won: we go without a target."""


def frontier_key(frontier: np.ndarray) -> int:
    """What names a frontier's cells and their order (a C / NC row is over them)."""
    return zlib.crc32(np.ascontiguousarray(frontier, dtype=np.int64).tobytes())


def c_targets(
    exchange: Exchange,
    team: Team,
    frontier: Frontier,
    policy: Policy,
    me: int | None,
    collaborative: bool = True,
) -> tuple[list[Cell | None], list[int]]:
    """C's (NC's) targets and rounds won, from every observer's row of squared distances."""
    n, cells = len(team.observers), frontier.cells
    key = frontier_key(cells)
    squared = np.zeros((n, len(cells)), dtype=np.int64)
    bidders = []
    if me is not None:
        squared[me] = squared_distances([team.observers[me]], cells)[0]
        exchange.offer(Offer([], squared[me].astype(np.float64), key))
        bidders.append(me)
    rows, cols = team.known.shape
    farthest = (rows - 1) ** 2 + (cols - 1) ** 2
    for o, offer in exchange.offers([o for o in range(n) if o != me]).items():
        values = np.asarray(offer.values, dtype=np.float64)
        # squared distances or no bid: whole, 0 … the map's diagonal squared (a value past
        # int64 would cast differently on different machines, and peers would part)
        if (
            offer.key == key
            and len(values) == len(cells)
            and bool(np.all((values >= 0) & (values <= farthest) & (values == np.round(values))))
        ):
            squared[o] = values.astype(np.int64)
            bidders.append(o)
    auction = Auction(
        cells,
        frontier.counts,
        squared,
        team.known.shape,
        alpha=policy.alpha,
        collaborative=collaborative,
    )
    return auction.rounds(sorted(bidders))


def cp_rows(
    exchange: Exchange, team: Team, ground: CpGround, me: int | None
) -> tuple[list[Cell | None], list[float]]:
    """CP's targets and their path costs as the bids tell them: our own row offered (the
    actor offers none), every observer's read; a robot whose row is missing gets no target.
    With tours the rows are the costs to the viewpoints, else to the clusters."""
    n = len(team.observers)
    tour = ground.tour
    kept = None
    if tour is None:
        kept = committed(
            team.commitment, team.known, ground.candidates, ground.graph, team.observers
        )
    groups = []
    if kept is None and tour is None:
        groups = clusters(ground.candidates, ground.scout)
    width = 1 if kept is not None else len(tour.points) if tour is not None else len(groups)
    if width == 0:
        return [None] * n, [float("inf")] * n
    rows: dict[int, Row] = {}
    if me is not None:
        costs = path_costs(ground.moving, [team.observers[me]])[0]
        if tour is not None:
            mine = rows[me] = tour_row(costs, tour)
        else:
            mine = rows[me] = row(costs, groups, kept[me] if kept is not None else None)
        if kept is not None:
            exchange.offer(Offer([kept[me] or team.observers[me]], np.array([_wire(mine.kept)])))
        else:
            exchange.offer(Offer(mine.cells, np.minimum(mine.near, _NO_WAY)))
    heard = exchange.offers([o for o in range(n) if o != me])
    for o in range(n):
        if o == me:
            continue
        offer = heard.get(o)
        if (
            offer is None
            or len(offer.values) != width
            or len(offer.cells) != width
            or not all(inside(team.known.shape, c) for c in offer.cells)
        ):
            rows[o] = Row(np.full(width, np.inf), [team.observers[o]] * width, float("inf"))
            continue
        values = [v if v < _NO_WAY else float("inf") for v in offer.values]
        rows[o] = Row(np.asarray(values), list(offer.cells), values[0])
    if kept is not None:
        return kept, [rows[o].kept if kept[o] is not None else float("inf") for o in range(n)]
    ordered = [rows[o] for o in range(n)]
    if tour is not None:
        return tour_choice(team, ordered, tour)
    return choose(ordered, worths(groups, team.known.shape, ground.scout))


def _wire(value: float) -> float:
    return value if value < _NO_WAY else _NO_WAY


def eb_moves(
    exchange: Exchange, choice: np.ndarray, observers: list[Cell], me: int | None
) -> tuple[list[Cell], bool]:
    """EB's moves from every observer's ranking of its adjacent cells (its bid), taken in the
    team's order: each takes its first cell no earlier one took. Whether every ranking came
    (a robot after a missing one stays)."""
    n = len(observers)
    rankings: dict[int, list[Cell]] = {}
    if me is not None:
        rankings[me] = ranking(choice, observers[me])
        exchange.offer(Offer(rankings[me], np.array([choice[c] for c in rankings[me]], float)))
    for o, offer in exchange.offers([o for o in range(n) if o != me]).items():
        near = set(adjacent(choice.shape, observers[o]))
        rankings[o] = [c for c in offer.cells if c in near]
    heard = next((j for j in range(n) if j not in rankings), n)  # those after a gap stay
    moves = brute_turns(observers[:heard], [rankings[j] for j in range(heard)])
    return moves + observers[heard:], heard == n


def settle_claims(
    exchange: Exchange,
    team: Team,
    graph: Graph,
    order: list[int],
    targets: list[Cell | None],
    won: list[int],
    mine: Path | None,
    me: int | None,
    method: str,
) -> tuple[list[Cell], list[Path | None], bool]:
    """Every observer's move from the claims, in `order` (`exploration.settle`'s rule, as the
    coordinator applies it); `targets` and `won` become the claimed ones. Whether every claim
    came: after a missing one, every later robot stays."""
    observers, actor = team.observers, team.actor
    occupied = {*observers, *([actor] if actor is not None else [])}
    moves = list(observers)
    paths: list[Path | None] = [None] * len(observers)
    rounds: set[int] = set()
    for j in order:
        if j == me:
            path = mine
        else:
            claim = exchange.claim_of(j)
            if claim is None:
                return _stay(targets, won, me, moves, paths, order, j)
            target = claim.target
            targets[j] = (
                target if target is not None and inside(graph.costs.shape, target) else None
            )
            won[j] = claim.won
            path = _path(claim.path, observers[j], graph.costs.shape)
        if won[j] >= 0 and won[j] in rounds:
            if j == me:
                exchange.conflict(won[j])
            targets[j], won[j], path = None, -1, None
        rounds.add(won[j])
        target = targets[j]
        if target is not None and crosses(graph, path):
            if j == me:
                path = search(graph, observers[j], target, method=method, who=j, keep=True)
                exchange.settle(list(path.cells) if path is not None else [])
            else:
                again = exchange.settled(j)
                if again is None:
                    return _stay(targets, won, me, moves, paths, order, j)
                path = _path(again, observers[j], graph.costs.shape)
        moves[j], paths[j] = step_of(graph, observers[j], path, occupied), path
    return moves, paths, True


def _stay(
    targets: list[Cell | None],
    won: list[int],
    me: int | None,
    moves: list[Cell],
    paths: list[Path | None],
    order: list[int],
    missing: int,
) -> tuple[list[Cell], list[Path | None], bool]:
    """A claim is missing: we, if after it, stay without a target (its move is unknown)."""
    if me is not None and order.index(me) > order.index(missing):
        targets[me], won[me] = None, -1
    return moves, paths, False


def _path(cells: list[Cell], start: Cell, shape: tuple[int, int]) -> Path | None:
    """A claimed path, or None when there is none or it is none: not from the robot's cell,
    not a chain of adjacent cells, or off the map (the robot stays)."""
    if not cells or cells[0] != start or not all(inside(shape, c) for c in cells):
        return None
    if any(abs(a[0] - b[0]) + abs(a[1] - b[1]) != 1 for a, b in pairwise(cells)):
        return None
    return Path(list(cells), float(len(cells) - 1))


def peer_plan_step(
    exchange: Exchange, team: Team, policy: Policy, me: int | None
) -> tuple[StepPlan, list[Cell | None]]:
    """The step's plan as robot `me` (an observer's index; None: the actor) learns and makes its
    part of it, and every observer's target as far as it knows."""
    observers, actor, potential = team.observers, team.actor, team.potential
    frontier = frontier_of(team, policy)
    n = len(observers)
    targets: list[Cell | None] = [None] * n
    won = [-1] * n
    paths: list[Path | None] = [None] * n
    moves = list(observers)
    planning = frontier.count > 0
    lasting = potential  # EB's potential after the step; the others keep theirs
    count = frontier.count
    complete = True  # every bid and claim the step needed is in
    route = actor_route(team, policy)
    if planning:
        share = exploration(policy.algorithm).bid(exchange, team, frontier, policy, route, me)
        if isinstance(share, Observers):  # an algorithm that needs no claims (EB)
            targets, moves, paths = share.targets, share.moves, share.paths
            count, lasting, complete = share.count, share.potential, share.complete
        else:
            graph, targets, won, count = share.graph, share.targets, share.won, share.count
            mine = None
            if me is not None:
                aim(graph, observers, targets)  # every step, as the coordinator's first paths do
                target = targets[me]
                if target is not None:
                    mine = first_path(
                        graph, observers, me, target, method=policy.method, known=share.seeing
                    )
                exchange.claim(Claim(target, won[me], list(mine.cells) if mine is not None else []))
            moves, paths, complete = settle_claims(
                exchange, team, graph, share.order, targets, won, mine, me, policy.method
            )
    final = list(moves)
    actor_next = destination = actor_path = None
    if complete:
        final, actor_next, destination, actor_path = actor_phase(team, policy, moves, paths, route)
    elif actor is not None:
        actor_next = actor  # a claim is missing: the actor waits, nobody gives way
    if me is not None and not complete:
        final[me] = moves[me]  # nor do we give way, not knowing where the others go
    exchange.done()
    plan = StepPlan(final, targets, paths, actor_next, destination, actor_path, count, lasting)
    return plan, targets
