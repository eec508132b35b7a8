"""The choices a mission is run with: the exploration algorithm and its parameters, the actor's
policy and the planner — names every layer agrees on, checked where they are made."""

from __future__ import annotations

import math
from dataclasses import dataclass

from base.plugins import is_place, load

#: The exploration algorithms, by name: where each one is, "module:attribute" (an object with
#: `coordinator.algorithm.Exploration`'s methods), imported the first time a step is planned
#: with it. C (cost–utility with the utility discount), NC (without it), EB (potentials);
#: beyond the paper, CP (path costs, an optimal assignment to frontier clusters, commitment).
#: A name of the form "module:attribute" is an algorithm too (a plug-in: every process that
#: plans imports it), and `register_algorithm` adds a row.
ALGORITHMS: dict[str, str] = {
    "C": "coordinator.paper_rules:COLLABORATIVE",
    "NC": "coordinator.paper_rules:NON_COLLABORATIVE",
    "EB": "coordinator.paper_rules:BRUTE",
    "CP": "coordinator.cp_rules:CP",
}


def register_algorithm(name: str, where: str) -> None:
    """One row more: `name` is the algorithm at `where` ("module:attribute")."""
    if not is_place(where):
        raise ValueError(f"an algorithm is found at 'module:attribute', not {where!r}")
    ALGORITHMS[name] = where


def where_algorithm(name: str) -> str:
    """Where the algorithm `name` is ("module:attribute"); ValueError for no algorithm."""
    if name in ALGORITHMS:
        return ALGORITHMS[name]
    if is_place(name):
        return name
    known = ", ".join(ALGORITHMS)
    raise ValueError(
        f"algorithm must be one of {known} or a plug-in 'module:attribute', not {name!r}"
    )


def load_algorithm(name: str) -> object:
    """The algorithm object named `name`, imported; ValueError saying why there is none."""
    return load(where_algorithm(name), f"algorithm {name!r}")


#: the actor's policies: MA (heads for the explored cell nearest the goal), NMA (waits);
#: beyond the paper, OA (follows an optimistic route, unknown cells taken as free)
POLICIES = ("MA", "NMA", "OA")
#: the planners of coordinator/planning.py, and "auto" (a cost model picks one)
METHODS = ("scan", "heap", "bidir-scan", "bidir-heap", "astar", "csgraph", "auto")


@dataclass(frozen=True)
class Policy:
    """How the team decides: exploration algorithm and its parameters, actor policy, planner."""

    algorithm: str = "C"
    alpha: float = 30.0
    penalty: float = 1.0
    actor: str = "MA"
    method: str = "auto"
    #: Beyond the paper: observers may plan through the actor's cell, and the actor steps off
    #: the observers' paths while it has no route, so it never corks the way it waits on.
    give_way: bool = True
    #: Beyond the paper: when C's or NC's plan comes back to a state with nothing new seen (a
    #: cycle: the plan is a function of the state), the observers move by EB's potentials
    #: until a new cell is seen, then go back to the algorithm. Off: the run ends `stalled`.
    escape: bool = False

    def __post_init__(self) -> None:
        where_algorithm(self.algorithm)  # a name, or a plug-in's place; imported on first use
        if self.actor not in POLICIES:
            raise ValueError(f"actor policy must be one of {POLICIES}, not {self.actor!r}")
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, not {self.method!r}")
        if not (0 <= self.alpha < math.inf and 0 <= self.penalty < math.inf):
            raise ValueError("alpha and penalty must be finite, non-negative numbers")


#: A mission launched from a file: as `Policy()`, but it does not give up on a cycle of the
#: plan (escape); the paper's experiments and `seeingeye explore` keep the paper's rule.
LAUNCHED = Policy(escape=True)
