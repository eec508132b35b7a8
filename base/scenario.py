"""A mission's setting: the true map, where robots start, the goal; checked up front."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from base.errors import ScenarioError
from base.grid import FREE, UNKNOWN, Cell, cell_label, inside


@dataclass(frozen=True)
class Scenario:
    """The world the observers explore; `actor` and `goal` are both set or both None."""

    truth: np.ndarray
    observers: tuple[Cell, ...]
    actor: Cell | None = None
    goal: Cell | None = None
    name: str = "map"

    def check(self) -> Scenario:
        """Raise ScenarioError with one clear sentence for anything that cannot be run."""
        where = self.name
        if np.any(self.truth == UNKNOWN):
            raise ScenarioError(f"{where}: the world map has unknown '?' cells; use # and . only")
        if not self.observers:
            raise ScenarioError("at least one observer is needed")
        free = int(np.count_nonzero(self.truth == FREE))
        robots = len(self.observers) + (self.actor is not None)
        if robots > free:
            cells = "cell" if free == 1 else "cells"
            raise ScenarioError(f"{where}: {robots} robots but only {free} free {cells}")
        if (self.actor is None) != (self.goal is None):
            raise ScenarioError("the actor and its goal go together: give both or neither")
        seen: dict[Cell, str] = {}
        named = [(f"observer {i}", c) for i, c in enumerate(self.observers, start=1)]
        if self.actor is not None:
            named.append(("the actor", self.actor))
        if self.goal is not None:
            self._check_cell(where, "the goal", self.goal)
        for who, cell in named:
            self._check_cell(where, f"{who}'s start", cell)
            if cell in seen:
                raise ScenarioError(
                    f"{where}: {who} and {seen[cell]} both start on {cell_label(cell)}"
                )
            seen[cell] = who
            if who != "the actor" and cell == self.goal:
                raise ScenarioError(f"{where}: {who} starts on the goal {cell_label(cell)}")
        return self

    def _check_cell(self, where: str, what: str, cell: Cell) -> None:
        rows, cols = self.truth.shape
        if not inside(self.truth.shape, cell):
            raise ScenarioError(
                f"{where}: {what} {cell_label(cell)} is outside the {rows} × {cols} map"
            )
        if self.truth[cell] != FREE:
            raise ScenarioError(f"{where}: {what} {cell_label(cell)} is an obstacle")
