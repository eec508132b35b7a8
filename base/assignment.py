"""A minimum-cost assignment: which detection is which track. Pure, no I/O.

`assign(cost)` answers what `scipy.optimize.linear_sum_assignment` answers (the same total cost;
rows ascending), by the Hungarian method with potentials, O(n² m) for n ≤ m. It is here, not
imported, because `scipy.optimize` takes 0.9 s to import, most of a restarted camera's way back
into the mission (issue 15: back within 2 s of the kill); the tracks are a few dozen at most.
The camera (tracks to detections) and CP (observers to frontier clusters) use it;
`tests/test_camera.py` holds it to scipy's answer on random matrices.
"""

from __future__ import annotations

import numpy as np


def assign(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of a minimum-cost assignment of a finite cost matrix: every row
    to its own column, or every column to its own row, whichever are fewer; rows ascending."""
    cost = np.asarray(cost, dtype=float)
    if cost.ndim != 2 or not np.isfinite(cost).all():
        raise ValueError("assign: a 2-D matrix of finite costs")
    if cost.size == 0:
        return np.empty(0, dtype=int), np.empty(0, dtype=int)
    flipped = cost.shape[0] > cost.shape[1]
    a = cost.T if flipped else cost
    n, m = a.shape
    u, v = np.zeros(n + 1), np.zeros(m + 1)  # the potentials of rows and columns, 1-based
    owner = np.zeros(m + 1, dtype=int)  # column → its row (1-based; 0: free); column 0: the root
    for i in range(1, n + 1):
        owner[0] = i
        j0 = 0
        least = np.full(m + 1, np.inf)  # per column, the least reduced cost from the tree
        used = np.zeros(m + 1, dtype=bool)
        way = np.zeros(m + 1, dtype=int)  # per column, the column before it on its path
        while True:  # grow the tree until it reaches a free column
            used[j0] = True
            row = owner[j0]
            free = ~used[1:]
            reduced = a[row - 1] - u[row] - v[1:]
            better = free & (reduced < least[1:])
            least[1:][better] = reduced[better]
            way[1:][better] = j0
            j1 = int(np.argmin(np.where(free, least[1:], np.inf))) + 1
            delta = least[j1]
            u[owner[used]] += delta
            v[used] -= delta
            least[1:][free] -= delta
            j0 = j1
            if owner[j0] == 0:
                break
        while j0:  # the augmenting path, back to the root
            j1 = way[j0]
            owner[j0] = owner[j1]
            j0 = j1
    cols = np.flatnonzero(owner[1:])
    rows = owner[1:][cols] - 1
    if flipped:
        rows, cols = cols, rows
    order = np.argsort(rows)
    return rows[order], cols[order]
