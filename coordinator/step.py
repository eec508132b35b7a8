"""One exploration step (the paper's outer loop): every robot's next cell from the known map."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from base.grid import FREE, OBSTACLE, UNKNOWN, Cell, unknown_neighbours
from base.policy import Policy
from coordinator.actor import actor_move, optimistic_move, optimistic_route
from coordinator.algorithm import exploration
from coordinator.cp import (
    Commitment,
    Row,
    cp_moves,
    cp_targets,
    path_costs,
    reachable,
    route_weights,
)
from coordinator.exploration import give_way
from coordinator.incremental import PlanState
from coordinator.planning import Graph, Path, arc_costs, search
from coordinator.tours import Tour, tour_ground, tour_row, tour_targets


class Team(NamedTuple):
    """What the coordinator knows at the start of a step: everything a plan depends on."""

    known: np.ndarray
    observers: list[Cell]
    actor: Cell | None = None
    goal: Cell | None = None
    potential: np.ndarray | None = None  # EB's potential map P
    commitment: Commitment | None = None  # CP's targets of the step before
    state: PlanState | None = None  # what planning keeps between steps (same plans, sooner)


@dataclass(frozen=True)
class StepPlan:
    """What the coordinator decides for one step."""

    observers_next: list[Cell]
    targets: list[Cell | None]
    paths: list[Path | None]
    actor_next: Cell | None
    actor_destination: Cell | None
    actor_path: Path | None
    frontier: int
    potential: np.ndarray | None

    @property
    def explored(self) -> bool:
        """No frontier is left: exploration is complete."""
        return self.frontier == 0


@dataclass(frozen=True)
class Frontier:
    """What the observers plan on in a step: F (free cells of the observer map with an unknown
    SV cell) and their unknown counts, and the cells no observer may target or cross."""

    cells: np.ndarray  # (F, 2)
    counts: np.ndarray  # unknown SV cells of each
    unknown: np.ndarray  # every cell's unknown SV count, from the known map
    closed: list[Cell]  # the goal (and, under the paper's rules, the actor's cell)
    forbidden: list[Cell]  # the actor's cell and the goal: EB never chooses them

    @property
    def count(self) -> int:
        return len(self.cells)


def frontier_of(team: Team, policy: Policy) -> Frontier:
    """SPEC §4.2 steps 1–2: the observer map's frontier."""
    known, observers, actor, goal = team.known, team.observers, team.actor, team.goal
    forbidden = [c for c in (actor, goal) if c is not None]
    # with give-way the actor's cell is only occupied, not closed
    closed = [goal] if policy.give_way and goal is not None else forbidden
    if team.state is not None:
        team.state.update(known)
        unknown, cells = team.state.unknown, team.state.frontier([*observers, *closed])
        return Frontier(cells, unknown[cells[:, 0], cells[:, 1]], unknown, closed, forbidden)
    observer_map = known.copy()
    for cell in (*observers, *closed):
        observer_map[cell] = OBSTACLE
    # unknown counts come from the known map: an unseen goal still needs seeing
    unknown = unknown_neighbours(known)
    frontier = (observer_map == FREE) & (unknown > 0)
    return Frontier(np.argwhere(frontier), unknown[frontier], unknown, closed, forbidden)


def observer_graph(team: Team, frontier: Frontier) -> Graph:
    """The observers' planning graph of a step, the closed cells blocked."""
    if team.state is not None:
        graph = team.state.graph()
    else:
        graph = Graph(arc_costs(team.known, "observer", frontier.unknown))
    for cell in frontier.closed:
        graph.block(cell)
    return graph


def plan_step(team: Team, policy: Policy) -> StepPlan:
    """Plan one step: the observers first, by the policy's algorithm (`coordinator.algorithm`:
    C, NC, EB, CP or a plug-in), the actor last (MA / NMA / OA)."""
    observers = team.observers
    frontier = frontier_of(team, policy)
    targets: list[Cell | None] = [None] * len(observers)
    paths: list[Path | None] = [None] * len(observers)
    moves = list(observers)
    count, potential = frontier.count, team.potential
    route = actor_route(team, policy)
    if frontier.count:
        planned = exploration(policy.algorithm).plan(team, frontier, policy, route)
        targets, moves, paths = planned.targets, planned.moves, planned.paths
        count, potential = planned.count, planned.potential
    moves, actor_next, destination, actor_path = actor_phase(team, policy, moves, paths, route)
    return StepPlan(moves, targets, paths, actor_next, destination, actor_path, count, potential)


class CpGround(NamedTuple):
    """What CP plans a step on, the same for the coordinator and every auction peer."""

    graph: Graph  # the observers' graph, the closed cells and the actor's cell blocked
    candidates: np.ndarray  # the cells that may be targets
    frontier: int  # |F| as far as CP goes: the frontier cells some observer can reach
    others: list[Cell]  # robots planned elsewhere (the actor)
    scout: np.ndarray | None  # with OA: the weights of the actor's route's unknown cells
    tour: Tour | None  # without an actor, on a small map: coverage tours instead of clusters

    @property
    def moving(self) -> Graph:
        """The graph observers plan their moves on: the optimistic one with tours."""
        return self.graph if self.tour is None else self.tour.graph


def cp_ground(team: Team, frontier: Frontier, route: Path | None) -> CpGround:
    """A frontier cell seen across a wall is no frontier CP waits on (exploration is
    complete when no observer can reach one). The actor's cell is blocked (no target, no
    way, though it counts as reachable: the actor moves on); with OA the targets weigh the
    actor's optimistic `route` (scouting). Without an actor, on a small map, the observers
    cover the floor by tours (`coordinator.tours`)."""
    graph = observer_graph(team, frontier)
    candidates = np.zeros(team.known.shape, dtype=bool)
    candidates[tuple(frontier.cells.T)] = True
    candidates &= reachable(graph.costs > 0, team.observers)
    count = int(np.count_nonzero(candidates))
    others = []
    scout = None
    tour = None
    if team.actor is not None:
        graph.block(team.actor)
        candidates[team.actor] = False
        others = [team.actor]
        scout = route_weights(team.known, route)
    elif count:
        tour = tour_ground(graph, team.known, team.observers)
    return CpGround(graph, candidates, count, others, scout, tour)


def tour_choice(team: Team, rows: list[Row], tour: Tour) -> tuple[list[Cell | None], list[float]]:
    """The tours' targets from every observer's row, the last step's targets kept first
    (none at the start) while they stand (`tours.tour_targets`)."""
    commitment = team.commitment
    if commitment is None or len(commitment.targets) != len(team.observers):
        kept: list[Cell | None] = [None] * len(team.observers)
        seen = True
    else:
        kept = list(commitment.targets)
        seen = commitment.unknown != int(np.count_nonzero(team.known == UNKNOWN))
    return tour_targets(rows, tour, team.observers, kept, seen)


def cp_phase(
    team: Team, frontier: Frontier, policy: Policy, route: Path | None
) -> tuple[list[Cell | None], list[Cell], list[Path | None], int]:
    """CP's targets, moves and paths, and |F| as far as CP goes."""
    g = cp_ground(team, frontier, route)
    if g.tour is not None:
        costs = path_costs(g.tour.graph, team.observers)
        chosen, keys = tour_choice(team, [tour_row(c, g.tour) for c in costs], g.tour)
    else:
        chosen, keys = cp_targets(
            g.graph, team.known, g.candidates, team.observers, team.commitment, g.scout
        )
    known = None if g.tour is None else team.known
    targets, moves, paths = cp_moves(
        g.moving, team.observers, chosen, keys, g.others, method=policy.method, known=known
    )
    return targets, moves, paths, g.frontier


#: OA does not step onto the next cells of an observer's path, this many of them.
AHEAD = 3


def _ahead(shape: tuple[int, int], paths: list[Path | None]) -> np.ndarray:
    """The cells the observers are about to walk through (their paths' next AHEAD cells)."""
    ahead = np.zeros(shape, dtype=bool)
    for path in paths:
        if path is not None and len(path.cells) > 1:
            ahead[tuple(np.transpose(path.cells[1 : 1 + AHEAD]))] = True
    return ahead


def actor_route(team: Team, policy: Policy) -> Path | None:
    """The OA actor's route this step, planned once: the one the observers scout, give way
    on, and the actor follows (None: no OA actor, or no route)."""
    if policy.actor != "OA" or team.actor is None or team.goal is None:
        return None
    return optimistic_route(team.known, team.actor, team.goal, method=policy.method)


def actor_phase(
    team: Team,
    policy: Policy,
    moves: list[Cell],
    paths: list[Path | None],
    route: Path | None = None,
) -> tuple[list[Cell], Cell | None, Cell | None, Path | None]:
    """After the observers: idle observers on the actor's route step aside (give-way), then the
    actor plans last with every observer's current and next cell blocked. The observers'
    moves (after give-way), the actor's next cell, destination and path. `route` is OA's
    (`actor_route`)."""
    known, observers, actor, goal = team.known, team.observers, team.actor, team.goal
    if actor is None or goal is None:
        return moves, None, None, None
    oa = policy.actor == "OA"
    actor_costs = arc_costs(known, "actor")
    if policy.give_way and any(m == o for m, o in zip(moves, observers, strict=True)):
        way = route if oa else search(actor_costs, actor, goal, method=policy.method)
        if way is not None:
            moves = give_way(known, observers, moves, way.cells, [actor, goal])
    avoid = None
    if policy.give_way:
        avoid = np.zeros(known.shape, dtype=bool)
        for path in paths:
            if path is not None:
                avoid[tuple(np.transpose(path.cells))] = True
    if oa:
        destination, actor_path, actor_next = optimistic_move(
            known,
            actor,
            goal,
            observers,
            moves,
            route,
            method=policy.method,
            avoid=avoid,
            ahead=_ahead(known.shape, paths) if policy.give_way else None,
        )
        return moves, actor_next, destination, actor_path
    graph = Graph(actor_costs)
    for cell in (*observers, *moves):
        graph.block(cell)
    destination, actor_path = actor_move(
        graph, actor, goal, policy=policy.actor, method=policy.method, avoid=avoid
    )
    actor_next = actor if actor_path is None else actor_path.next_cell
    return moves, actor_next, destination, actor_path
