"""Worlds larger than the lab: shipped maps tiled up, with unexplored patches (for benchmarks)."""

from __future__ import annotations

import numpy as np

from base.grid import FREE, UNKNOWN


def tiled(base: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """`base` repeated to fill rows × cols, mirrored on every other tile so walls meet open
    cells rather than each other (the free space of a connected base stays connected when
    its border is free where it meets the mirror)."""
    r, c = base.shape
    pattern = np.block([[base, base[:, ::-1]], [base[::-1, :], base[::-1, ::-1]]])
    reps = (-(-rows // (2 * r)), -(-cols // (2 * c)))
    return np.tile(pattern, reps)[:rows, :cols].copy()


def with_unknown_patches(
    known: np.ndarray, fraction: float, seed: int, keep: list[tuple[int, int]]
) -> np.ndarray:
    """A copy of `known` with square patches made unknown until about `fraction` of cells are;
    the cells in `keep` stay as they were."""
    rng = np.random.default_rng(seed)
    out = known.copy()
    rows, cols = out.shape
    side = max(2, int(np.sqrt(out.size) / 20))
    target = int(fraction * out.size)
    while np.count_nonzero(out == UNKNOWN) < target:
        r, c = int(rng.integers(rows)), int(rng.integers(cols))
        out[r : r + side, c : c + side] = UNKNOWN
    for cell in keep:
        out[cell] = known[cell]
    return out


def free_corner(known: np.ndarray, from_end: bool) -> tuple[int, int]:
    """The free cell nearest the top-left corner (or the bottom-right one), scanning rows."""
    cells = np.argwhere(known == FREE)
    order = cells.sum(axis=1)
    pick = cells[np.argmax(order)] if from_end else cells[np.argmin(order)]
    return int(pick[0]), int(pick[1])
