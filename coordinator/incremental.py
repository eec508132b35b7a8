"""What the planning keeps from one step to the next, kept up to date from the cells that
changed instead of recomputed (issue 18).

A `PlanState` belongs to one mission loop (`mission.run_mission` makes it; `Team.state`
hands it to `plan_step`). Each step it compares the known map with the one it saw last and
updates, around the changed cells only:

- every cell's count of unknown SV cells (`grid.unknown_neighbours`);
- the known map's frontier (free cells with an unknown SV cell), as sorted cell indices;
- the observers' entry costs (`planning.arc_costs`) and the padded flat list the Python
  searches read, which it lends to one `Graph` a step and takes back the cells that graph
  blocked;
- the guides (`planning.Guides`): each robot's distance fields to its latest goals, made on
  the map with unknown cells as frontier cells; a field stays valid for good (exploring
  only raises costs), so a robot heading for the same goal for a hundred steps searches
  its way guided by one field made once;
- each robot's last guided path, which its next search to the same goal reads first
  (`planning._still_shortest`: the rest of it, when still a shortest path);
- the fields made on today's map, by goal and cap: a field reaches as far as this step's
  farthest observer heading for its goal (`aim`), so the robots sharing a goal share one
  field. A field is a function of the map, the goal and the cap only, and every peer of an
  auction knows every target: each makes the field the coordinator would.

Everything but the guides and paths equals what a step computes from scratch, to the cell
(the tests hold it to that); they change only which of several shortest paths is found. A
restarted process starts with an empty state: the same plans, but for such ties.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence

import numpy as np

from base.grid import FREE, OBSTACLE, UNKNOWN, Cell, unknown_neighbours
from coordinator.planning import (
    FRONTIER_ARC,
    GUIDED_CELLS,
    INTERIOR_ARC,
    NEW_GOAL_US_PER_CELL,
    Graph,
    Guide,
    arc_costs,
    reversed_field,
    reversed_weights,
)

#: A mission loop keeps a state on maps this large or larger (below, planning from scratch
#: is as quick: 2 ms a step at 10⁴ cells); the same as `planning.GUIDED_CELLS`.
INCREMENTAL_CELLS = GUIDED_CELLS
#: Each robot's guides to its latest goals (a robot's goal may swap back and forth).
GUIDES_PER_ROBOT = 2
#: More changed cells than this share of the map and the state is rebuilt instead.
REBUILD_SHARE = 0.05
#: A guide reaches this many times the Manhattan way's cost in interior cells (and is
#: made again, `GUIDE_GROWTH` times as far, until it reaches the robot).
GUIDE_REACH = 1.25
GUIDE_GROWTH = 1.5
#: A goal this near (in tenths) another goal of the robot's is served by that goal's guide.
SHIFT_MOST = 6 * INTERIOR_ARC


class PlanState:
    """The unknown counts, the frontier, the observers' costs and guides, across steps."""

    def __init__(self) -> None:
        self._known = np.zeros((0, 0), dtype=np.int8)  # padded with obstacles
        self._unknown = np.zeros((0, 0), dtype=np.int8)  # padded, unknown SV counts
        self._costs = np.zeros((0, 0), dtype=np.int32)  # padded observers' entry costs
        self._frontier = np.zeros(0, dtype=np.int64)  # padded flat indices, ascending
        self._flat: list[int] = []
        self._lent: Graph | None = None
        self._hopeful = np.zeros((0, 0), dtype=np.int32)  # costs with unknown cells as frontier
        self._weights = np.zeros((0, 4))  # the reversed hopeful graph (`reversed_weights`)
        self._guides: dict[int, OrderedDict[Cell, Guide]] = {}
        self._paths: dict[int, tuple[Cell, list[int]]] = {}  # each robot's last guided path
        self._aims: dict[Cell, int] = {}  # this step's targets: the farthest observer's way
        self._targets: list[Cell | None] = []  # the targets of the last step aimed
        self._fields: dict[tuple[Cell, int], Guide] = {}  # made on today's map: goal, cap

    # --- what a step reads ----------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, int]:
        rows, cols = self._known.shape
        return rows - 2, cols - 2

    @property
    def unknown(self) -> np.ndarray:
        """Every cell's count of unknown SV cells (a view: do not write)."""
        return self._unknown[1:-1, 1:-1]

    @property
    def costs(self) -> np.ndarray:
        """The observers' entry costs in tenths, no cell blocked (a view: do not write)."""
        return self._costs[1:-1, 1:-1]

    def frontier(self, without: Sequence[Cell] = ()) -> np.ndarray:
        """The known map's frontier cells but `without`'s, (F, 2) in row-major order, laid out
        as `np.argwhere`'s (column-major: the auction's sums over a cell's two coordinates
        run ten times faster so)."""
        cells, width = self._frontier, self._known.shape[1]
        if without:
            cells = cells[~np.isin(cells, [(r + 1) * width + c + 1 for r, c in without])]
        rows, cols = divmod(cells, width)
        return np.stack((rows - 1, cols - 1)).T

    def graph(self) -> Graph:
        """The observers' graph of this step, on the kept flat list. Lending it again takes
        back what the graph lent before blocked."""
        self._take_back()
        self._lent = Graph(self.costs, flat=self._flat, guides=self)
        return self._lent

    # --- keeping up to date ---------------------------------------------------------------

    def update(self, known: np.ndarray) -> None:
        """Bring the state to `known`, the map a step plans on."""
        self._take_back()
        self._aims = {}
        if known.shape != self.shape:
            self._forget()
            self._rebuild(known)
            return
        inner = self._known[1:-1, 1:-1]
        changed = np.flatnonzero(inner != known)
        if changed.size == 0:
            return
        self._fields.clear()  # the guides' graph changes
        if np.any(inner.ravel()[changed] != UNKNOWN):
            self._forget()  # a known cell changed (a wreck, freed): costs may fall
        if changed.size > REBUILD_SHARE * known.size:
            self._rebuild(known)
            return
        width = self._known.shape[1]
        cols_ = known.shape[1]
        padded = changed + width + 1 + 2 * (changed // cols_)
        new, old = known.ravel()[changed], self._known.flat[padded]
        delta = (new == UNKNOWN).astype(np.int8) - (old == UNKNOWN)
        self._known.flat[padded] = new
        moved = padded[delta != 0]
        offsets = np.array([dr * width + dc for dr in (-1, 0, 1) for dc in (-1, 0, 1)])
        for offset in offsets:
            np.add.at(self._unknown.reshape(-1), moved + offset, delta[delta != 0])
        around = np.unique((padded[:, None] + offsets).ravel())
        self._recost(around)
        # the guides' graph: a slot's weight reads its cell and its neighbour
        wider = np.unique((around[:, None] + [0, -1, 1, -width, width]).ravel())
        rows, cols = np.divmod(wider, width)
        keep = (rows >= 1) & (rows <= known.shape[0]) & (cols >= 1) & (cols <= cols_)
        inner_cells = (rows[keep] - 1) * cols_ + cols[keep] - 1
        hopeful = self._hopeful.reshape(-1)
        hopeful[inner_cells] = np.where(
            known.ravel()[inner_cells] == UNKNOWN, FRONTIER_ARC, self.costs.ravel()[inner_cells]
        )
        self._weights[inner_cells] = reversed_weights(self._hopeful, inner_cells)

    def _recost(self, cells: np.ndarray) -> None:
        """Costs, flat list and frontier anew at `cells` (padded flat indices)."""
        known, unknown = self._known.reshape(-1)[cells], self._unknown.reshape(-1)[cells]
        free = known == FREE
        edge = free & (unknown > 0)
        costs = np.where(edge, FRONTIER_ARC, np.where(free, INTERIOR_ARC, 0)).astype(np.int32)
        self._costs.reshape(-1)[cells] = costs
        flat = self._flat
        for index, cost in zip(cells.tolist(), costs.tolist(), strict=True):
            flat[index] = cost
        # the sorted frontier changed in place: no sort, only the cells that came and went
        frontier = self._frontier
        at = np.searchsorted(frontier, cells)
        was = (
            frontier[np.minimum(at, len(frontier) - 1)] == cells if len(frontier) else edge & False
        )
        if np.any(gone := was & ~edge):
            frontier = np.delete(frontier, at[gone])
        if np.any(came := edge & ~was):
            frontier = np.insert(frontier, np.searchsorted(frontier, cells[came]), cells[came])
        self._frontier = frontier

    def _rebuild(self, known: np.ndarray) -> None:
        self._known = np.pad(known, 1, constant_values=OBSTACLE).astype(np.int8)
        self._unknown = np.pad(unknown_neighbours(known), 1)
        self._costs = np.pad(arc_costs(known, "observer", self.unknown), 1)
        self._flat = self._costs.ravel().tolist()
        self._frontier = np.flatnonzero(self._costs == FRONTIER_ARC)
        self._hopeful = np.where(known == UNKNOWN, FRONTIER_ARC, self.costs).astype(np.int32)
        self._weights = reversed_weights(self._hopeful)
        self._lent = None

    def _take_back(self) -> None:
        lent = self._lent
        if lent is not None:
            costs, flat = self._costs.reshape(-1), self._flat
            for index in lent.blocked:
                flat[index] = int(costs[index])
            lent.blocked.clear()
            self._lent = None

    # --- guides -----------------------------------------------------------------------------

    def guide(
        self, who: int, start: Cell, goal: Cell, *, make: bool, own: bool = False
    ) -> Guide | None:
        """`planning.Guides`: robot `who`'s guide to `goal`, made now if `make` (with `own`,
        a field of the goal's own, not one of a goal nearby, shifted)."""
        kept = self._guides.setdefault(who, OrderedDict())
        guide = kept.get(goal)
        if guide is not None:
            kept.move_to_end(goal)
            return guide
        if not make:
            return None
        width = self._known.shape[1]
        there = (goal[0] + 1) * width + goal[1] + 1
        for near in [] if own else list(kept.values())[::-1]:
            apart = near.costs[there]
            if near.shift == 0 and apart <= SHIFT_MOST and near.reached(there):
                guide = near._replace(shift=apart)
                break
        else:
            manhattan = abs(start[0] - goal[0]) + abs(start[1] - goal[1])
            cap = int(GUIDE_REACH * INTERIOR_ARC * max(manhattan, self._aims.get(goal, 0)))
            reach = (start[0] + 1) * width + start[1] + 1
            reached = -1
            while True:
                guide = self._field(goal, cap)
                if guide.reached(reach):
                    break
                if guide.cells == reached:  # all there is: nothing else reaches the goal
                    guide = guide.closed()
                    break
                reached = guide.cells
                cap = max(int(cap * GUIDE_GROWTH), cap + INTERIOR_ARC + 1)  # past the next ring
        kept[goal] = guide
        while len(kept) > GUIDES_PER_ROBOT:
            kept.popitem(last=False)
        return guide

    def aim(self, observers: list[Cell], targets: list[Cell | None]) -> dict[Cell, float]:
        """`planning.Guides`: this step's targets (`update` forgets them); the last step's
        tell which robots are new to their goal."""
        aims: dict[Cell, int] = {}
        new: dict[Cell, float] = {}
        last = self._targets if len(self._targets) == len(targets) else [None] * len(targets)
        for (r, c), target, before in zip(observers, targets, last, strict=True):
            if target is not None:
                way = abs(r - target[0]) + abs(c - target[1])
                aims[target] = max(aims.get(target, 0), way)
                if target != before:
                    new[target] = new.get(target, 0.0) + NEW_GOAL_US_PER_CELL * way
        self._aims, self._targets = aims, list(targets)
        return new

    def _field(self, goal: Cell, cap: int) -> Guide:
        """The field to `goal` up to `cap` on today's map: made once, whoever asks."""
        field = self._fields.get((goal, cap))
        if field is None:
            field = self._fields[goal, cap] = reversed_field(self._weights, self.shape, goal, cap)
        return field

    def drop(self, who: int, goal: Cell) -> None:
        """`planning.Guides`: forget robot `who`'s guide to `goal`."""
        self._guides.get(who, OrderedDict()).pop(goal, None)
        self._paths.pop(who, None)

    def last_path(self, who: int, goal: Cell) -> list[int] | None:
        """`planning.Guides`: robot `who`'s last guided path, if it led to `goal`."""
        kept = self._paths.get(who)
        return kept[1] if kept is not None and kept[0] == goal else None

    def keep_path(self, who: int, goal: Cell, nodes: list[int]) -> None:
        """`planning.Guides`: robot `who`'s guided path to `goal`, for its next search."""
        self._paths[who] = goal, nodes

    def _forget(self) -> None:
        self._guides.clear()
        self._paths.clear()
        self._fields.clear()
