"""CP, beyond the paper, as a `coordinator.algorithm.Exploration`: path costs, an optimal
assignment to frontier clusters (or, without an actor on small maps, coverage tours), the
commitment to last step's targets and the leader rule (`coordinator.cp`, `coordinator.tours`).
Pure: no I/O."""

from __future__ import annotations

from dataclasses import dataclass

from base.policy import Policy
from coordinator.algorithm import Bidding, Observers
from coordinator.cp import lead
from coordinator.peer_step import Exchange, cp_rows
from coordinator.planning import Path
from coordinator.step import Frontier, Team, cp_ground, cp_phase


@dataclass(frozen=True)
class CostPaths:
    stalls: bool = True  # its state holds its targets too (`Team.commitment`)
    commits: bool = True

    def plan(self, team: Team, frontier: Frontier, policy: Policy, route: Path | None) -> Observers:
        targets, moves, paths, count = cp_phase(team, frontier, policy, route)
        return Observers(targets, moves, paths, count, team.potential)

    def bid(
        self,
        exchange: Exchange,
        team: Team,
        frontier: Frontier,
        policy: Policy,
        route: Path | None,
        me: int | None,
    ) -> Bidding:
        ground = cp_ground(team, frontier, route)
        chosen, keys = cp_rows(exchange, team, ground, me)
        seeing = None if ground.tour is None else team.known
        targets, order = lead(
            ground.moving, team.observers, chosen, keys, method=policy.method, known=seeing
        )
        n = len(team.observers)
        return Bidding(ground.moving, targets, [-1] * n, order, ground.frontier, seeing)


CP = CostPaths()
