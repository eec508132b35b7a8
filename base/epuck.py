"""The e-puck's mechanics and the floor's cells: what the robot, the world and the camera share.

Coordinates follow SPEC §2: metres, x along the map's rows, y along its columns, θ from the
x axis; cell ⟨k, j⟩ (0-based) spans [k, k + 1) × [j, j + 1) tenths of a metre.
"""

from __future__ import annotations

import math

from base.grid import Cell

CELL = 0.10  # metres per cell side
WHEEL_DIAMETER = 0.041
WHEEL_BASE = 0.053  # between the wheels
STEPS_PER_TURN = 1000
STEP_LENGTH = math.pi * WHEEL_DIAMETER / STEPS_PER_TURN  # metres of floor per wheel step
MAX_WHEEL = 1000  # steps/s, the firmware's clamp
V_MAX = MAX_WHEEL * STEP_LENGTH  # m/s, about 0.129
RADIUS = 0.035  # the body's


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


def footprint(x: float, y: float, radius: float = RADIUS) -> list[Cell]:
    """Every cell the disc at (x, y) overlaps."""
    return [
        (r, c)
        for r in range(math.floor((x - radius) / CELL), math.floor((x + radius) / CELL) + 1)
        for c in range(math.floor((y - radius) / CELL), math.floor((y + radius) / CELL) + 1)
        if distance_to_cell(x, y, r, c) < radius
    ]


def front_leds(x: float, y: float, theta: float, ring: float) -> list[tuple[float, float]]:
    """The three front LEDs' floor positions: A ahead, B at +45°, C at −45° on the ring."""
    return [
        (x + ring * math.cos(theta + a), y + ring * math.sin(theta + a))
        for a in (0.0, math.pi / 4, -math.pi / 4)
    ]
