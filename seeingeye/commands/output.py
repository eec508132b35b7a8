"""Maps drawn in the terminal, with marks over them."""

from __future__ import annotations

import numpy as np

from base.grid import Cell
from base.mapfile import format_map


def draw(grid: np.ndarray, marks: dict[Cell, str]) -> str:
    """The grid in map-file characters, with row and column numbers and `marks` over it."""
    lines = [list(line) for line in format_map(grid)]
    for (r, c), char in marks.items():
        lines[r][c] = char
    cols = grid.shape[1]
    tens = "".join(str((j // 10) % 10) if j >= 10 else " " for j in range(1, cols + 1))
    ones = "".join(str(j % 10) for j in range(1, cols + 1))
    rows = [f"     {tens}", f"     {ones}"]
    rows += [f"{k:>3}  {''.join(line)}" for k, line in enumerate(lines, start=1)]
    return "\n".join(rows)
