"""Writing what commands produce: JSON files and maps drawn in the terminal."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from seeingeye.errors import InputError
from seeingeye.grid import Cell
from seeingeye.mapfile import format_map


def write_json(path: str, data: object) -> None:
    """Write JSON, creating the folder; an unwritable path is a user error."""
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    except OSError as err:
        raise InputError(f"{path}: cannot write: {err.strerror or err}") from err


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
