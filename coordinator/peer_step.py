"""One robot's share of a step's plan in auction mode: `plan_step` spread over the peers.

The same pure functions `plan_step` composes, in the order the peers can agree on them:

1. C / NC: rounds of bids. In each round every observer without a target offers its best
   U − αV; once it holds every live bidder's bid of the round, each peer applies the same rule
   (`winner`: the best value, ties to the observer first in the team's order) and the same
   utility discount. An observer stops bidding once it has won. EB needs no auction.
2. Reservations, in the team's order: an observer waits for every earlier observer's
   reservation (its next cell), plans its own move around them and makes its own. A robot
   that lacks an earlier reservation stays: it cannot know which cell is taken, and staying
   never collides, since every robot's current cell is closed to the others. A reservation
   claiming a round an earlier one already won (two peers that saw different bids) loses its
   target: no round is won twice.
   CP: every observer offers its own row, its path costs to every frontier cluster (or, while
   the last targets stand, to its own); every peer solves the same assignment and the same
   leader rule from the same rows, and reservations go in the leader rule's order.
3. Once every reservation is in, `actor_phase` (give-way, the actor last). A peer missing a
   reservation neither gives way nor, as the actor, moves.

What travels between the peers is the `Exchange`'s business (`agents.peer`: the bus).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from base.grid import Cell
from base.policy import Policy
from coordinator.cp import Row, choose, clusters, committed, lead, path_costs, row, worths
from coordinator.exploration import (
    Auction,
    brute_choice,
    brute_move,
    observer_move,
    reserve,
    winner,
)
from coordinator.planning import Graph, Path
from coordinator.step import (
    CpGround,
    Frontier,
    StepPlan,
    Team,
    actor_phase,
    actor_route,
    cp_ground,
    frontier_of,
    observer_graph,
    tour_choice,
)
from coordinator.tours import tour_row

#: A CP row's "no way there", on the wire (a message's numbers are finite).
_NO_WAY = 1e9


@dataclass(frozen=True)
class Claim:
    """A robot's reservation: its next cell, its target, the round it won (−1: none), its path."""

    move: Cell | None
    target: Cell | None = None
    won: int = -1
    path: list[Cell] = field(default_factory=list)


class Exchange(Protocol):
    """What a peer's planning says to the others and hears from them, robots by team index."""

    def bid(self, round_: int, cell: Cell, value: float) -> None:
        """Offer our bid of a round."""

    def offer(self, cells: list[Cell], values: list[float]) -> None:
        """Offer all our bids at once, rounds 0, 1, … (CP's row)."""

    def bids(self, round_: int, others: list[int]) -> dict[int, tuple[float, Cell]]:
        """The others' bids of a round (value, frontier cell), once in or given up on: a robot
        missing from the answer is out of the step's auction."""
        ...

    def claim(self, robot: int) -> Claim | None:
        """An earlier robot's reservation, once in (None: gone or silent past the bound)."""
        ...

    def reserve(self, claim: Claim) -> None:
        """Make our reservation."""

    def conflict(self, round_: int) -> None:
        """We won a round an earlier robot had already won: we go without a target."""


def auction_target(
    exchange: Exchange, team: Team, frontier: Frontier, policy: Policy, me: int
) -> tuple[Cell | None, int]:
    """The rounds of C / NC until we win one: our target and the round (None, −1: none)."""
    n = len(team.observers)
    auction = Auction(
        frontier.cells,
        frontier.counts,
        team.observers,
        team.known.shape,
        alpha=policy.alpha,
        collaborative=policy.algorithm == "C",
    )
    index = {(int(r), int(c)): f for f, (r, c) in enumerate(frontier.cells)}
    waiting = list(range(n))
    for round_ in range(n):
        value, f = auction.bid(me)
        exchange.bid(round_, (int(frontier.cells[f, 0]), int(frontier.cells[f, 1])), value)
        bids = {me: (value, f)}
        others = [o for o in waiting if o != me]
        heard = exchange.bids(round_, others)
        for o in others:
            got = heard.get(o)
            f_o = None if got is None else index.get((int(got[1][0]), int(got[1][1])))
            if got is None or f_o is None:  # out of this step's auction
                waiting.remove(o)
            else:
                bids[o] = (got[0], f_o)
        w = winner(bids)
        awarded = auction.award(bids[w][1])
        if w == me:
            return awarded, round_
        waiting.remove(w)
    return None, -1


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
            exchange.offer([kept[me] or team.observers[me]], [_wire(mine.kept)])
        else:
            exchange.offer(mine.cells, [_wire(v) for v in mine.near])
    others = [o for o in range(n) if o != me]
    heard: dict[int, list[tuple[float, Cell]]] = {o: [] for o in others}
    for round_ in range(width):
        got = exchange.bids(round_, [o for o in others if len(heard[o]) == round_])
        for o, bid in got.items():
            heard[o].append(bid)
    for o in others:
        values = [v if v < _NO_WAY else float("inf") for v, _ in heard[o]]
        if len(values) < width:
            values = [float("inf")] * width
        cells = [c for _, c in heard[o]] or [team.observers[o]] * width
        rows[o] = Row(np.asarray(values), cells, values[0])
    if kept is not None:
        return kept, [rows[o].kept if kept[o] is not None else float("inf") for o in range(n)]
    ordered = [rows[o] for o in range(n)]
    if tour is not None:
        return tour_choice(team, ordered, tour)
    return choose(ordered, worths(groups, team.known.shape, ground.scout))


def _wire(value: float) -> float:
    return value if value < _NO_WAY else _NO_WAY


def peer_plan_step(
    exchange: Exchange, team: Team, policy: Policy, me: int | None
) -> tuple[StepPlan, list[Cell | None]]:
    """The step's plan as robot `me` (an observer's index; None: the actor) learns and makes its
    part of it, and every observer's target as far as it knows."""
    known, observers, actor, potential = team.known, team.observers, team.actor, team.potential
    frontier = frontier_of(team, policy)
    n = len(observers)
    targets: list[Cell | None] = [None] * n
    won = [-1] * n
    paths: list[Path | None] = [None] * n
    moves = list(observers)
    planning = frontier.count > 0
    if policy.algorithm == "EB" and potential is None:
        potential = np.zeros(known.shape)
    choice: np.ndarray | None = None
    graph: Graph | None = None
    lasting = potential  # EB's potential after the step; the others keep theirs
    order = list(range(n))
    count = frontier.count
    route = actor_route(team, policy)
    if planning and policy.algorithm == "CP":
        ground = cp_ground(team, frontier, route)
        graph, count = ground.moving, ground.frontier
        chosen, keys = cp_rows(exchange, team, ground, me)
        targets, order = lead(graph, observers, chosen, keys, method=policy.method)
    elif planning and policy.algorithm == "EB":
        assert potential is not None
        choice, lasting = brute_choice(
            potential, known, observers, frontier.forbidden, penalty=policy.penalty
        )
    elif planning:
        graph = observer_graph(team, frontier)
        if me is not None:
            targets[me], won[me] = auction_target(exchange, team, frontier, policy, me)
    occupied = {*observers, *([actor] if actor is not None else [])}
    complete = True  # every reservation so far is in
    reserved = False
    for j in order if planning else []:
        if j == me:
            if not complete:
                targets[j], won[j] = None, -1  # an earlier robot's move is unknown: stay
            elif any(won[k] == won[j] >= 0 for k in range(j)):
                exchange.conflict(won[j])
                targets[j], won[j] = None, -1
            if choice is not None:
                moves[j] = brute_move(choice, observers[j]) if complete else observers[j]
            elif targets[j] is not None:
                assert graph is not None
                moves[j], paths[j] = observer_move(
                    graph, observers[j], targets[j], occupied, method=policy.method, who=j
                )
        else:
            claim = exchange.claim(j)
            if claim is None:
                complete = False
                continue
            moves[j], targets[j], won[j] = claim.move or observers[j], claim.target, claim.won
            if claim.path:
                paths[j] = Path(list(claim.path), float(len(claim.path) - 1))
            if graph is not None and moves[j] != observers[j] and moves[j] not in occupied:
                reserve(graph, occupied, moves[j])
        if choice is not None:
            choice[moves[j]] = np.inf
        if j == me:
            path = paths[j]
            cells = list(path.cells) if path is not None else []
            exchange.reserve(Claim(moves[j], targets[j], won[j], cells))
            reserved = True
    final = list(moves)
    actor_next = destination = actor_path = None
    if complete:
        final, actor_next, destination, actor_path = actor_phase(team, policy, moves, paths, route)
    elif actor is not None:
        actor_next = actor  # a reservation is missing: the actor waits, nobody gives way
    if me is not None and not complete:
        final[me] = moves[me]  # nor do we give way, not knowing where the others go
    if not reserved:  # the actor, and everyone when there was nothing to plan
        if me is None:
            cells = list(actor_path.cells) if actor_path is not None else []
            exchange.reserve(Claim(actor_next, path=cells))
        else:
            exchange.reserve(Claim(final[me]))
    plan = StepPlan(final, targets, paths, actor_next, destination, actor_path, count, lasting)
    return plan, targets
