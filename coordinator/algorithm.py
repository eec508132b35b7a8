"""What an exploration algorithm is: the observers' part of a step, planned for the whole team
(`plan`, the coordinator's and the step simulator's) and as one robot's share in auction mode
(`bid`), and the two facts the mission loop needs of it. Pure: no I/O.

An algorithm is an object with these methods, named in `base.policy.ALGORITHMS` (or by its
own "module:attribute": a plug-in); `exploration(name)` finds it. Adding one is a module and a
row. The paper's three are in `paper_rules`, CP in `cp_rules`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING, Protocol

import numpy as np

from base.grid import Cell
from base.policy import Policy, load_algorithm
from coordinator.planning import Graph, Path

if TYPE_CHECKING:
    from coordinator.peer_step import Exchange
    from coordinator.step import Frontier, Team


@dataclass
class Observers:
    """The observers' plan of a step: each one's target (None: none), next cell and path, |F|
    as the algorithm counts it, EB's potential after the step, and (auction) whether every
    bid the plan needed came."""

    targets: list[Cell | None]
    moves: list[Cell]
    paths: list[Path | None]
    count: int
    potential: np.ndarray | None = None
    complete: bool = True


@dataclass
class Bidding:
    """One robot's share of a step in auction mode, up to the claims: every observer's target
    and the round it won it in (−1: none), from the sealed bids, the graph the paths are
    planned on, the order the claims are settled in, |F| as counted, and with tours the known
    map whose unknown cells the first paths see. `peer_step` makes the claims and settles."""

    graph: Graph
    targets: list[Cell | None]
    won: list[int]
    order: list[int]
    count: int
    seeing: np.ndarray | None = None


class Exploration(Protocol):
    """An exploration algorithm."""

    #: its plan is a function of the known map and the robots' cells (and its own targets,
    #: with `commits`): a state that comes back with nothing seen is a cycle
    stalls: bool
    #: it keeps its targets from one step to the next (`Team.commitment`)
    commits: bool

    def plan(self, team: Team, frontier: Frontier, policy: Policy, route: Path | None) -> Observers:
        """The observers' targets, moves and paths, for the whole team (a frontier is left)."""
        ...

    def bid(
        self,
        exchange: Exchange,
        team: Team,
        frontier: Frontier,
        policy: Policy,
        route: Path | None,
        me: int | None,
    ) -> Bidding | Observers:
        """Robot `me`'s share (an observer's index; None: the actor) over the `exchange`: its
        bid made and every other's heard; the targets for the claims to follow, or the moves
        themselves (an algorithm that needs no claims)."""
        ...


@cache
def exploration(name: str) -> Exploration:
    """The algorithm named `name` (ValueError: none such, or its module does not import)."""
    found = load_algorithm(name)
    missing = [m for m in ("plan", "bid", "stalls", "commits") if not hasattr(found, m)]
    if missing:
        raise ValueError(f"algorithm {name!r} has no {', '.join(missing)}")
    return found  # type: ignore[return-value]


class PlanAlike:
    """For an algorithm whose plan every robot can make alike, from what all of them know (a
    function of the team's state): each peer plans the whole team's moves and keeps its own
    robot's — no bids, no claims."""

    def bid(
        self,
        exchange: Exchange,
        team: Team,
        frontier: Frontier,
        policy: Policy,
        route: Path | None,
        me: int | None,
    ) -> Observers:
        return self.plan(team, frontier, policy, route)  # type: ignore[attr-defined, no-any-return]
