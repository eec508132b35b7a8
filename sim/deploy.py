"""A team deployed together on any floor, as robots are put down in a lab: the paper's fixed
starts fit only navlab's shape, so on a map of another shape each trial draws its own.

`team_starts(truth, observers, seed, actor=...)`: a seeded random free cell is the drop point;
the observers stand on the free cells nearest it by walk (breadth first, in a fixed order of
neighbours), the actor on the next nearest; its goal is a seeded free cell at least `FAR`
(60 %) of the farthest walk from the actor away. Every cell lies in the drop point's region,
which must hold the whole team and a goal; a drop point in a smaller region is drawn again.
Pure: no I/O; the same truth, size and seed give the same team.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from base.errors import ScenarioError
from base.grid import FREE, Cell

FAR = 0.6  # the goal's walk from the actor, at least this share of the farthest walk
DRAWS = 50  # drop points tried before the map is said to hold no region big enough


@dataclass(frozen=True)
class Team:
    observers: tuple[Cell, ...]
    actor: Cell | None
    goal: Cell | None


def walks(truth: np.ndarray, start: Cell) -> tuple[list[Cell], dict[Cell, int]]:
    """The free cells reachable from `start`, nearest first (breadth first: up, down, left,
    right), and each one's walk in cells."""
    rows, cols = truth.shape
    order = [start]
    far = {start: 0}
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if 0 <= nr < rows and 0 <= nc < cols and truth[nr, nc] == FREE and (nr, nc) not in far:
                far[(nr, nc)] = far[(r, c)] + 1
                order.append((nr, nc))
                queue.append((nr, nc))
    return order, far


def team_starts(
    truth: np.ndarray, observers: int, seed: int | tuple[int, ...], *, actor: bool = False
) -> Team:
    """The team of one trial (see the module's docstring); ScenarioError when no region of
    the map holds it."""
    rng = np.random.default_rng(seed)
    free = np.argwhere(truth == FREE)
    need = observers + (2 if actor else 0)  # the actor and a goal apart from the team
    if len(free) < need:
        raise ScenarioError(f"the map has {len(free)} free cells: too few for {need}")
    for _ in range(DRAWS):
        r, c = free[rng.integers(len(free))]
        order, _ = walks(truth, (int(r), int(c)))
        if len(order) < need:
            continue
        team = tuple(order[:observers])
        if not actor:
            return Team(team, None, None)
        beside = order[observers]
        _, far = walks(truth, beside)
        taken = {*team, beside}
        farthest = max(far.values())
        goals = sorted(cell for cell, d in far.items() if d >= FAR * farthest and cell not in taken)
        if not goals:
            continue
        return Team(team, beside, goals[int(rng.integers(len(goals)))])
    raise ScenarioError(
        f"no region of the map holds {observers} observer(s)"
        + (" and an actor with a goal" if actor else "")
        + f" ({DRAWS} drop points tried)"
    )
