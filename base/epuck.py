"""The robot model, the e-puck's: its mechanics, its body, its LEDs and its serial link, as
the agent's controller and link, the world's physics and firmware, and the camera (which
finds it by three of its LEDs) all take them. The floor's cells are `base.floor`'s.
"""

from __future__ import annotations

import math

from base.floor import CELL, distance_to_cell
from base.grid import Cell

# --- mechanics ------------------------------------------------------------------------
WHEEL_DIAMETER = 0.041
WHEEL_BASE = 0.053  # between the wheels
STEPS_PER_TURN = 1000
STEP_LENGTH = math.pi * WHEEL_DIAMETER / STEPS_PER_TURN  # metres of floor per wheel step
MAX_WHEEL = 1000  # steps/s, the firmware's clamp
V_MAX = MAX_WHEEL * STEP_LENGTH  # m/s, about 0.129
RADIUS = 0.035  # the body's

# --- LEDs -------------------------------------------------------------------------------
RING_LEDS = 8  # LEDs on the ring, numbered from the front
LED_RING = 0.034  # the LED ring's radius (R)
LED_HEIGHT = 0.04  # the LEDs above the floor (h)
#: the three front LEDs the camera finds a robot by: (ring LED, angle from the heading):
#: A ahead, B at +45°, C at −45°
FRONT_LEDS = ((0, 0.0), (1, math.pi / 4), (7, -math.pi / 4))

# --- the serial link (SerCom, shared/notes/epuck-protocol.md) ------------------------------
BAUD = 115200


def footprint(x: float, y: float, radius: float = RADIUS) -> list[Cell]:
    """Every cell the disc at (x, y) overlaps."""
    return [
        (r, c)
        for r in range(math.floor((x - radius) / CELL), math.floor((x + radius) / CELL) + 1)
        for c in range(math.floor((y - radius) / CELL), math.floor((y + radius) / CELL) + 1)
        if distance_to_cell(x, y, r, c) < radius
    ]


def front_leds(x: float, y: float, theta: float, ring: float) -> list[tuple[float, float]]:
    """The three front LEDs' floor positions (A, B, C of `FRONT_LEDS`) on the ring."""
    return [(x + ring * math.cos(theta + a), y + ring * math.sin(theta + a)) for _, a in FRONT_LEDS]
