"""Arenas we did not draw: random maps in three families, so findings can be tried off navlab.

- `strips`: cardboard strips as on navlab: a handful of straight one-cell walls, some leaning on
  each other as L and T shapes, some as three sides of a room.
- `rooms`: an office floor: hallways down both sides, a corridor across (and sometimes a second
  one down the middle), rooms on either side with one or two doorways each.
- `scatter`: boxes from 1 × 1 to 3 × 3 strewn over the floor, never touching one another.

Every map holds FREE and OBSTACLE only and its free space is one 4-connected region, so every
free cell can be explored. On navlab's 20 × 27 the cells the paper's protocols use (every start
of `exploration_starts` and `actor_starts` for one to four observers, and the goal) are free
too, so `Row.scenarios` runs on a generated arena as on navlab. A map depends on the family,
the seed and the shape only (`numpy.random.default_rng(seed)`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from base.grid import FREE, OBSTACLE, Cell, inside

FAMILIES = ("strips", "rooms", "scatter")
SHAPE = (20, 27)  # navlab's, the shape the protocols' cells are for
MIN_SHAPE = (12, 16)  # the rooms' layout (hallways, a corridor, rooms 3 deep) needs this much
DRAWS = 50  # whole maps drawn before a seed is given up

_Draw = Callable[[np.random.Generator, tuple[int, int], np.ndarray], np.ndarray]
_Strip = tuple[list[Cell], bool]  # its cells, and whether it runs down (else across)


def protocol_cells(shape: tuple[int, int]) -> set[Cell]:
    """The cells the exploration and actor protocols need free, for one to four observers:
    every observer's and actor's start and the goal. An empty set for a shape other than
    navlab's, where those cells mean nothing."""
    if tuple(shape) != SHAPE:
        return set()
    # Imported here: sim.experiments brings the whole simulator (scipy too), and the command
    # line imports this module to build its parser, for every command.
    from sim.experiments import GOAL, actor_starts, exploration_starts

    cells = {GOAL}
    for observers in range(1, 5):
        for starts in exploration_starts(observers):
            cells.update(starts)
        for starts, actor in actor_starts(observers):
            cells.update(starts)
            cells.add(actor)
    return cells


def generate(family: str, seed: int, shape: tuple[int, int] = SHAPE) -> np.ndarray:
    """A map of `family` (one of FAMILIES), the same for the same family, seed and shape.

    The family draws walls, the protocol's cells are cleared, and free pockets apart from the
    protocol's cells (on another shape: apart from the largest free region) are filled in. A
    draw that cut a protocol cell off is thrown away and the next one taken from the same
    generator; ValueError after DRAWS of them, or for an unknown family or a too small shape.
    """
    if family not in FAMILIES:
        raise ValueError(f"unknown arena family {family!r}: choose from {', '.join(FAMILIES)}")
    rows, cols = shape
    if rows < MIN_SHAPE[0] or cols < MIN_SHAPE[1]:
        raise ValueError(
            f"a {rows} × {cols} arena is too small: at least {MIN_SHAPE[0]} × {MIN_SHAPE[1]}"
        )
    keep = protocol_cells(shape)
    reserved = np.zeros(shape, dtype=bool)
    for cell in keep:
        reserved[cell] = True
    rng = np.random.default_rng(seed)
    for _ in range(DRAWS):
        grid = _DRAW[family](rng, (rows, cols), reserved)
        grid[reserved] = FREE
        if (joined := _one_region(grid, keep)) is not None:
            return joined
    raise ValueError(
        f"{family} seed {seed}: no map in {DRAWS} draws kept the protocol cells joined"
    )


def _one_region(grid: np.ndarray, keep: set[Cell]) -> np.ndarray | None:
    """`grid` with every free cell outside the region of `keep` (or the largest region) made an
    obstacle; None if the cells of `keep` lie in different regions."""
    labels = _regions(grid == FREE)
    if keep:
        found = {int(labels[cell]) for cell in keep}
        if len(found) != 1:
            return None
        main = found.pop()
    else:
        sizes = np.bincount(labels.ravel())
        if len(sizes) < 2:
            return None
        main = int(np.argmax(sizes[1:])) + 1
    grid[(labels != main) & (grid == FREE)] = OBSTACLE
    return grid


def _regions(free: np.ndarray) -> np.ndarray:
    """Each cell's 4-connected free region, numbered from 1 (0 for obstacles): a depth-first
    flood over the flattened grid with a blocked border, so no step needs a bounds check."""
    rows, cols = free.shape
    padded = np.zeros((rows + 2, cols + 2), dtype=bool)
    padded[1:-1, 1:-1] = free
    open_ = padded.ravel().tolist()
    labels = [0] * len(open_)
    steps = (-(cols + 2), cols + 2, -1, 1)
    count = 0
    for start, is_open in enumerate(open_):
        if not is_open or labels[start]:
            continue
        count += 1
        labels[start] = count
        stack = [start]
        while stack:
            here = stack.pop()
            for step in steps:
                there = here + step
                if open_[there] and not labels[there]:
                    labels[there] = count
                    stack.append(there)
    return np.array(labels, dtype=np.int32).reshape(rows + 2, cols + 2)[1:-1, 1:-1]


def _thick(wall: np.ndarray) -> bool:
    """Whether some 2 × 2 block is all wall (a strip is one cell thick)."""
    return bool((wall[:-1, :-1] & wall[1:, :-1] & wall[:-1, 1:] & wall[1:, 1:]).any())


# --- strips ------------------------------------------------------------------------------


def _line(start: Cell, down: bool, sign: int, length: int) -> list[Cell]:
    dr, dc = (sign, 0) if down else (0, sign)
    return [(start[0] + k * dr, start[1] + k * dc) for k in range(length)]


def _loose_strip(rng: np.random.Generator, shape: tuple[int, int], length: int) -> _Strip:
    """A strip anywhere it fits on the map, down or across."""
    down = bool(rng.random() < 0.5)
    rows, cols = (shape[0] - length + 1, shape[1]) if down else (shape[0], shape[1] - length + 1)
    return _line((int(rng.integers(rows)), int(rng.integers(cols))), down, 1, length), down


def _strip_piece(
    rng: np.random.Generator, shape: tuple[int, int], strips: list[_Strip], room: bool
) -> list[_Strip]:
    """One to three strips to try: the first a long spine (6–9 cells), the second leaning on
    it; after that a loose strip, one leaning on another (from an end: an L; from its middle:
    a T), or, when `room`, three sides of a room (a U) open on the fourth."""
    if not strips:
        return [_loose_strip(rng, shape, int(rng.integers(6, 10)))]
    kind = 0.5 if len(strips) == 1 else rng.random()
    if room and kind < 0.2:
        base, down = _loose_strip(rng, shape, int(rng.integers(4, 10)))
        sign, side = int(rng.choice((-1, 1))), int(rng.integers(3, 8))
        sides = [(_line(end, not down, sign, side), not down) for end in (base[0], base[-1])]
        return [(base, down), *sides]
    if kind < 0.65:
        cells, down = strips[int(rng.integers(len(strips)))]
        ends = rng.random() < 0.5  # from an end half the time, else from anywhere along it
        at = cells[int(rng.choice((0, -1)))] if ends else cells[int(rng.integers(len(cells)))]
        sign = int(rng.choice((-1, 1)))
        return [(_line(at, not down, sign, int(rng.integers(3, 10))), not down)]
    return [_loose_strip(rng, shape, int(rng.integers(3, 10)))]


def _strips(rng: np.random.Generator, shape: tuple[int, int], reserved: np.ndarray) -> np.ndarray:
    """A handful of strips (6–12 on navlab's 540 cells, as many per cell on another shape).
    A piece that does not fit (see `_fits`) is drawn again, within a bounded number of tries."""
    grid = np.full(shape, FREE, dtype=np.int8)
    wanted = max(2, round(int(rng.integers(6, 13)) * grid.size / (SHAPE[0] * SHAPE[1])))
    strips: list[_Strip] = []
    for _ in range(40 * wanted):
        if len(strips) >= wanted:
            break
        piece = _strip_piece(rng, shape, strips, room=len(strips) + 3 <= wanted)
        if (trial := _fits(grid, reserved, strips, piece)) is not None:
            grid = trial
            strips += piece
    return grid


def _fits(
    grid: np.ndarray, reserved: np.ndarray, strips: list[_Strip], piece: list[_Strip]
) -> np.ndarray | None:
    """`grid` with `piece` drawn, or None if the piece leaves the map, covers a protocol cell,
    lies on the walls already there (more than the one cell it leans on), runs on from a
    strip of its own direction (two strips in line would read as one longer than 9), thickens
    a wall to two cells, or cuts the free space in two."""
    cells = {cell for line, _ in piece for cell in line}
    if not all(inside(grid.shape, cell) for cell in cells):
        return None
    where = tuple(np.array(sorted(cells)).T)
    if reserved[where].any() or np.count_nonzero(grid[where] == OBSTACLE) > 1:
        return None
    for line, down in piece:
        ahead = {(2 * line[0][0] - line[1][0], 2 * line[0][1] - line[1][1])}
        ahead.add((2 * line[-1][0] - line[-2][0], 2 * line[-1][1] - line[-2][1]))
        parallel = {cell for other, along in strips if along == down for cell in other}
        if parallel & (ahead | set(line)):
            return None
    trial = grid.copy()
    trial[where] = OBSTACLE
    wall = trial == OBSTACLE
    if _thick(wall) or _regions(~wall).max() > 1:
        return None
    return trial


# --- rooms -------------------------------------------------------------------------------


def _split(rng: np.random.Generator, length: int, low: int = 3, high: int = 8) -> list[int]:
    """`length` (at least `low`) cells cut into pieces of `low`–`high` cells with a one-cell
    wall between each two, in random order."""
    sizes = []
    rest = length
    while rest > high:
        size = int(rng.integers(low, min(high, rest - low - 1) + 1))
        sizes.append(size)
        rest -= size + 1
    sizes.append(rest)
    return [int(size) for size in rng.permutation(sizes)]


def _door(rng: np.random.Generator, low: int, high: int) -> tuple[int, int]:
    """A doorway of 1 or 2 cells within `low`..`high` on a wall: its first cell and width."""
    width = 2 if high > low and rng.random() < 0.5 else 1
    return int(rng.integers(low, high - width + 2)), width


def _rooms(rng: np.random.Generator, shape: tuple[int, int], reserved: np.ndarray) -> np.ndarray:
    """Hallways 3–4 cells wide down both sides (where the protocols start their robots), a
    corridor 2–3 wide across, with probability ½ a second one down the middle, and between
    them rooms 3–8 cells wide and deep, stacked away from the corridor.

    Walls are one cell thick and the block's two side walls have no doorway. A room's own
    doorway (1–2 cells) opens towards the corridor: onto it, or into the room in front; a room
    with none behind it that borders the middle corridor may get a second onto that. So every
    room has one or two doorways and is reached from the corridor, and a corridor wall loses
    at most 2 cells to each room along it (at least 3 wide, and a wall between two rooms).
    `reserved` is not needed: the hallways hold the starts, and the goal is cleared after.
    """
    rows, cols = shape
    grid = np.full(shape, FREE, dtype=np.int8)
    left, right = int(rng.integers(3, 5)), cols - 1 - int(rng.integers(3, 5))
    width = int(rng.integers(2, 4))
    top = int(rng.integers(4, rows - width - 3))  # the corridor's first row; rooms ≥ 3 deep
    grid[:, [left, right]] = OBSTACLE
    grid[[top - 1, top + width], left : right + 1] = OBSTACLE
    spans = [(left + 1, right - 1)]
    middle: tuple[int, int] | None = None  # the middle corridor's first column and width
    across = int(rng.integers(2, 4))
    if rng.random() < 0.5 and right - left - 1 >= 8 + across:
        first = int(rng.integers(left + 5, right - across - 3))
        middle = (first, across)
        grid[:, [first - 1, first + across]] = OBSTACLE
        spans = [(left + 1, first - 2), (first + across + 1, right - 1)]
    bands = ((0, top - 2, 1), (top + width + 1, rows - 1, -1))  # rows, towards the corridor
    for low, high, towards in bands:
        for start, end in spans:
            col = start
            for room_width in _split(rng, end - start + 1):
                cols_ = (col, col + room_width - 1)
                if cols_[1] < end:
                    grid[low : high + 1, cols_[1] + 1] = OBSTACLE
                side = None  # a wall of this room on the middle corridor
                if middle is not None and cols_[1] + 1 == middle[0] - 1:
                    side = middle[0] - 1
                elif middle is not None and cols_[0] - 1 == middle[0] + middle[1]:
                    side = cols_[0] - 1
                _stack(rng, grid, (low, high, towards), cols_, side)
                col += room_width + 1
    grid[top : top + width, :] = FREE
    if middle is not None:
        grid[:, middle[0] : middle[0] + middle[1]] = FREE
    return grid


def _stack(
    rng: np.random.Generator,
    grid: np.ndarray,
    band: tuple[int, int, int],
    cols: tuple[int, int],
    side: int | None,
) -> None:
    """The rooms of one column of a band, front (next to the corridor) to back, with their
    walls and doorways drawn into `grid`."""
    low, high, towards = band
    depths = _split(rng, high - low + 1)
    near = high if towards == 1 else low  # the room's row next to the wall it opens through
    for k, depth in enumerate(depths):
        far = near - towards * (depth - 1)
        door_row = near + towards
        if k < len(depths) - 1:
            grid[far - towards, cols[0] : cols[1] + 1] = OBSTACLE
        first, width = _door(rng, *cols)
        grid[door_row, first : first + width] = FREE
        if k == len(depths) - 1 and side is not None and rng.random() < 0.5:
            at, wide = _door(rng, min(near, far), max(near, far))
            grid[at : at + wide, side] = FREE
        near = far - 2 * towards


# --- scatter -----------------------------------------------------------------------------


def _scatter(rng: np.random.Generator, shape: tuple[int, int], reserved: np.ndarray) -> np.ndarray:
    """Boxes of 1–3 × 1–3 cells dropped at random until 10–20 % (drawn once per map) of the
    cells are covered; a box that would cover a protocol cell, or touch another box even at a
    corner, is dropped elsewhere. Boxes kept apart cannot wall in a pocket, and no wall runs
    longer than a box."""
    rows, cols = shape
    grid = np.full(shape, FREE, dtype=np.int8)
    target = math.ceil(rng.uniform(0.10, 0.20) * grid.size)
    covered = 0
    for _ in range(100 * target):
        if covered >= target:
            break
        high, wide = (int(v) for v in rng.integers(1, 4, size=2))
        r, c = int(rng.integers(rows - high + 1)), int(rng.integers(cols - wide + 1))
        if reserved[r : r + high, c : c + wide].any():
            continue
        if (grid[max(r - 1, 0) : r + high + 1, max(c - 1, 0) : c + wide + 1] == OBSTACLE).any():
            continue
        grid[r : r + high, c : c + wide] = OBSTACLE
        covered += high * wide
    return grid


_DRAW: dict[str, _Draw] = {"strips": _strips, "rooms": _rooms, "scatter": _scatter}
