"""The floor's cells in metres: what the robots, the world and the camera share, whatever
the robot.

Coordinates follow SPEC §2: metres, x along the map's rows, y along its columns, θ from the
x axis; cell ⟨k, j⟩ (0-based) spans [k, k + 1) × [j, j + 1) cells of `CELL` metres.
"""

from __future__ import annotations

import math

from base.grid import Cell

CELL = 0.10  # metres per cell side


def centre(cell: Cell) -> tuple[float, float]:
    """Cell ⟨k, j⟩'s centre."""
    return (cell[0] + 0.5) * CELL, (cell[1] + 0.5) * CELL


def cell_at(x: float, y: float) -> Cell:
    """The cell a point falls in."""
    return math.floor(x / CELL), math.floor(y / CELL)


def distance_to_cell(x: float, y: float, r: int, c: int) -> float:
    """Metres from the point (x, y) to cell ⟨r, c⟩'s square (0 inside it)."""
    dx = max(r * CELL - x, 0.0, x - (r + 1) * CELL)
    dy = max(c * CELL - y, 0.0, y - (c + 1) * CELL)
    return math.hypot(dx, dy)
