"""The grid model of SPEC §2–3: cell states, neighbourhoods, frontier, sensing and metrics.

Arrays are int8 with UNKNOWN = -1, FREE = 0, OBSTACLE = 1, indexed 0-based (row, col).
People read cells 1-based as ⟨k, j⟩: `parse_cell` and `cell_label` convert at the edge.
"""

from __future__ import annotations

import re
from itertools import pairwise

import numpy as np

from base.errors import InputError

UNKNOWN = -1
FREE = 0
OBSTACLE = 1

Cell = tuple[int, int]

#: SA, the four adjacent cells, in the fixed order every rule uses to break ties.
ADJACENT: tuple[Cell, ...] = ((-1, 0), (1, 0), (0, -1), (0, 1))


#: The letter of each move of ADJACENT: up a row, down a row, left, right.
MOVES = "UDLR"


def moves_of(cells: list[Cell]) -> str:
    """A chain of adjacent cells as its moves from the first, a letter each."""
    step = {d: m for d, m in zip(ADJACENT, MOVES, strict=True)}
    return "".join(step[(b[0] - a[0], b[1] - a[1])] for a, b in pairwise(cells))


def cells_of(start: Cell, moves: str, shape: tuple[int, int]) -> list[Cell] | None:
    """The cells a chain of moves walks from `start`, or None when a letter is no move or
    the walk leaves the map."""
    way = {m: d for d, m in zip(ADJACENT, MOVES, strict=True)}
    cells = [start]
    for letter in moves:
        d = way.get(letter)
        if d is None:
            return None
        cell = (cells[-1][0] + d[0], cells[-1][1] + d[1])
        if not inside(shape, cell):
            return None
        cells.append(cell)
    return cells


def parse_cell(text: str) -> Cell:
    """Read a 1-based "K,J" label as a 0-based (row, col)."""
    parts = text.replace(" ", "").split(",")
    if len(parts) != 2 or not all(re.fullmatch(r"-?[0-9]+", p) for p in parts):
        raise InputError(f"cell {text!r}: expected K,J (two integers, 1-based)")
    return int(parts[0]) - 1, int(parts[1]) - 1


def parse_cells(text: str) -> list[Cell]:
    """Read "K,J;K,J;..." as 0-based cells."""
    return [parse_cell(part) for part in text.split(";") if part.strip()]


def cell_label(cell: Cell) -> str:
    """Write a 0-based (row, col) as the 1-based label "⟨k, j⟩" people read."""
    return f"⟨{cell[0] + 1}, {cell[1] + 1}⟩"


def inside(shape: tuple[int, int], cell: Cell) -> bool:
    return 0 <= cell[0] < shape[0] and 0 <= cell[1] < shape[1]


def adjacent(shape: tuple[int, int], cell: Cell) -> list[Cell]:
    """SA(cell) inside the map, in ADJACENT order."""
    r, c = cell
    return [(r + dr, c + dc) for dr, dc in ADJACENT if inside(shape, (r + dr, c + dc))]


def unknown_neighbours(known: np.ndarray) -> np.ndarray:
    """For every cell, how many cells of its SV (the 3 × 3 block, itself included) are unknown."""
    unknown = np.pad(known == UNKNOWN, 1).view(np.int8)
    column = unknown[:-2] + unknown[1:-1] + unknown[2:]  # the 3 × 3 sum, in two passes
    return column[:, :-2] + column[:, 1:-1] + column[:, 2:]


def frontier_mask(known: np.ndarray) -> np.ndarray:
    """F: free cells with at least one unknown cell in their SV."""
    return (known == FREE) & (unknown_neighbours(known) > 0)


def sense(known: np.ndarray, truth: np.ndarray, cell: Cell) -> int:
    """Reveal SV(cell) of `truth` into `known` (in place); return how many cells were new."""
    r, c = cell
    r0, r1 = max(r - 1, 0), min(r + 2, known.shape[0])
    c0, c1 = max(c - 1, 0), min(c + 2, known.shape[1])
    block = known[r0:r1, c0:c1]
    new = int(np.count_nonzero(block == UNKNOWN))
    block[...] = truth[r0:r1, c0:c1]
    return new


def sv_states(grid: np.ndarray, cell: Cell) -> list[tuple[int, int, int]]:
    """SV(cell) as (row, col, state) triples read from `grid` (the simulated radar's view)."""
    r0, c0 = max(cell[0] - 1, 0), max(cell[1] - 1, 0)
    block = grid[r0 : cell[0] + 2, c0 : cell[1] + 2]
    return [(r0 + r, c0 + c, int(v)) for (r, c), v in np.ndenumerate(block)]


def explored_percent(known: np.ndarray) -> float:
    """η: the percentage of the map's cells whose state is known."""
    return 100.0 * np.count_nonzero(known != UNKNOWN) / known.size


def redundancy_percent(step: int, new_cells: int, observers: int) -> float:
    """γ(n): 0 at the first step, then 100·(1 − β(n) / (3 · observers)).

    β(n) is the number of cells first explored at step n by any observer; a cell two
    observers reveal together counts once, so overlapping sensing shows as redundancy.
    """
    if step <= 1 or observers == 0:
        return 0.0
    return 100.0 * (1.0 - new_cells / (3.0 * observers))
