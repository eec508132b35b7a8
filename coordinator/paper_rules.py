"""The paper's exploration algorithms as `coordinator.algorithm.Exploration`s: C and NC
(frontier targets by U − αV, with the utility discount or without) and EB (potentials).
Pure: no I/O."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from base.policy import Policy
from coordinator.algorithm import Bidding, Observers
from coordinator.exploration import brute_choice, brute_moves, frontier_targets, observer_moves
from coordinator.peer_step import Exchange, c_targets, eb_moves
from coordinator.planning import Path
from coordinator.step import Frontier, Team, observer_graph


@dataclass(frozen=True)
class CostUtility:
    """C (`collaborative`: the utility discount of targets already given) or NC."""

    collaborative: bool
    stalls: bool = True
    commits: bool = False

    def plan(self, team: Team, frontier: Frontier, policy: Policy, route: Path | None) -> Observers:
        targets = frontier_targets(
            frontier.cells,
            frontier.counts,
            team.observers,
            team.known.shape,
            alpha=policy.alpha,
            collaborative=self.collaborative,
        )
        others = [team.actor] if team.actor is not None else []
        moves, paths = observer_moves(
            observer_graph(team, frontier), team.observers, targets, others, method=policy.method
        )
        return Observers(targets, moves, paths, frontier.count, team.potential)

    def bid(
        self,
        exchange: Exchange,
        team: Team,
        frontier: Frontier,
        policy: Policy,
        route: Path | None,
        me: int | None,
    ) -> Bidding:
        graph = observer_graph(team, frontier)
        targets, won = c_targets(exchange, team, frontier, policy, me, self.collaborative)
        return Bidding(graph, targets, won, list(range(len(team.observers))), frontier.count)


@dataclass(frozen=True)
class Potentials:
    """EB: each observer to the neighbouring cell of least potential, a potential that grows
    with every visit; not a function of the map and the cells alone, so it never cycles."""

    stalls: bool = False
    commits: bool = False

    def plan(self, team: Team, frontier: Frontier, policy: Policy, route: Path | None) -> Observers:
        potential = team.potential if team.potential is not None else np.zeros(team.known.shape)
        moves, potential = brute_moves(
            potential, team.known, team.observers, frontier.forbidden, penalty=policy.penalty
        )
        n = len(team.observers)
        return Observers([None] * n, moves, [None] * n, frontier.count, potential)

    def bid(
        self,
        exchange: Exchange,
        team: Team,
        frontier: Frontier,
        policy: Policy,
        route: Path | None,
        me: int | None,
    ) -> Observers:
        potential = team.potential if team.potential is not None else np.zeros(team.known.shape)
        choice, lasting = brute_choice(
            potential, team.known, team.observers, frontier.forbidden, penalty=policy.penalty
        )
        moves, complete = eb_moves(exchange, choice, team.observers, me)
        n = len(team.observers)
        return Observers([None] * n, moves, [None] * n, frontier.count, lasting, complete)


COLLABORATIVE = CostUtility(collaborative=True)
NON_COLLABORATIVE = CostUtility(collaborative=False)
BRUTE = Potentials()
