"""`seeingeye bench planning`: planners and the step cycle, timed beside their peers in one run.

Every figure is wall time on this machine, the best (or the median) of several repeats;
peers run on the very same inputs in the same process.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable

import numpy as np
from rich.console import Console
from rich.table import Table
from scipy.sparse import coo_array
from scipy.sparse.csgraph import dijkstra

from base.files import write_json
from base.grid import Cell
from base.mapfile import read_map
from base.policy import METHODS, Policy
from base.scenario import Scenario
from coordinator.planning import TENTHS, arc_costs, choose_method, shortest_path
from coordinator.step import Team, plan_step
from seeingeye.paths import MAPS
from sim.stepsim import run
from sim.worlds import free_corner, tiled, with_unknown_patches

PAPER_TABLE2 = {  # SPEC §4.5: ms per program cycle, Matlab on a 2 GHz Core 2 Duo
    "scan": (7.5, 17.3, 50.2),
    "heap": (8.5, 20.4, 47.7),
    "bidir-scan": (8.5, 15.1, 48.0),
    "bidir-heap": (10.9, 16.9, 41.6),
}
PAPER_STEP_MS = "15–20"
BUDGET_S = 45.0  # a planner whose next size is estimated to take longer is skipped


def _best_of(
    repeats: int, fn: Callable[..., object], *args: object, **kwargs: object
) -> tuple[float, object]:
    """The least wall time of `repeats` calls of fn(...), and what the last call returned."""
    best, result = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn(*args, **kwargs)
        best = min(best, time.perf_counter() - t0)
    return best, result


def record_teams(scenario: Scenario, policy: Policy, max_steps: int) -> list[Team]:
    """The inputs of every step of one run, copied, to replay through plan_step."""
    teams: list[Team] = []

    def keep(_step: int, team: Team, _plan: object) -> None:
        teams.append(team._replace(known=team.known.copy(), observers=list(team.observers)))

    run(scenario, policy, max_steps=max_steps, on_step=keep)
    return teams


def _cycle_times(teams: list[Team], policy: Policy, repeats: int) -> list[float]:
    """Seconds per plan_step for each recorded step (the best of `repeats`)."""
    return [_best_of(repeats, plan_step, team, policy)[0] for team in teams]


def table2(console: Console, repeats: int) -> dict[str, object]:
    """The paper's Table 2: mean program cycle, two observers, on 260 / 540 / 1080 cells."""
    maps = [("navlab-half.txt", 260), ("navlab.txt", 540), ("navlab-double.txt", 1080)]
    figures: dict[str, list[float]] = {m: [] for m in METHODS}
    for name, _cells in maps:
        truth = read_map(MAPS / name)
        scenario = Scenario(truth, ((3, 1), (5, 1)), name=name)
        teams = record_teams(scenario, Policy(algorithm="C", alpha=30.0), 3000)
        for method in METHODS:
            policy = Policy(algorithm="C", alpha=30.0, method=method)
            figures[method].append(1e3 * statistics.fmean(_cycle_times(teams, policy, repeats)))
    table = Table(title="Program cycle, 2 observers, C α=30: mean ms per step (paper: Table 2)")
    table.add_column("method")
    for _, cells in maps:
        table.add_column(f"{cells} cells", justify="right")
    for _, cells in maps:
        table.add_column(f"paper {cells}", justify="right")
    for method in METHODS:
        paper = PAPER_TABLE2.get(method, ("", "", ""))
        table.add_row(method, *(f"{v:.3f}" for v in figures[method]), *(str(p) for p in paper))
    console.print(table)
    return {"cells": [c for _, c in maps], "ms": figures, "paper_ms": PAPER_TABLE2}


# --- peers: what a user of scipy or networkx would write, graph building included ----------


def _arcs(known: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    costs = arc_costs(known, "observer")
    index = np.arange(costs.size).reshape(costs.shape)
    us, vs, ws = [], [], []
    for a, b in (
        ((slice(None, -1), slice(None)), (slice(1, None), slice(None))),
        ((slice(1, None), slice(None)), (slice(None, -1), slice(None))),
        ((slice(None), slice(None, -1)), (slice(None), slice(1, None))),
        ((slice(None), slice(1, None)), (slice(None), slice(None, -1))),
    ):
        ok = (costs[a] > 0) & (costs[b] > 0)
        us.append(index[a][ok])
        vs.append(index[b][ok])
        ws.append(costs[b][ok] / TENTHS)
    return np.concatenate(us), np.concatenate(vs), np.concatenate(ws)


def scipy_peer(known: np.ndarray, start: Cell, goal: Cell) -> float:
    u, v, w = _arcs(known)
    n = known.size
    matrix = coo_array((w, (u, v)), shape=(n, n)).tocsr()
    cols = known.shape[1]
    dist = dijkstra(matrix, directed=True, indices=start[0] * cols + start[1])
    return float(dist[goal[0] * cols + goal[1]])


def networkx_peer(known: np.ndarray, start: Cell, goal: Cell) -> float:
    import networkx as nx

    u, v, w = _arcs(known)
    graph = nx.DiGraph()
    graph.add_weighted_edges_from(zip(u.tolist(), v.tolist(), w.tolist(), strict=True))
    cols = known.shape[1]
    return float(
        nx.dijkstra_path_length(graph, start[0] * cols + start[1], goal[0] * cols + goal[1])
    )


def scaling(console: Console, shapes: list[tuple[int, int]], repeats: int) -> dict[str, object]:
    """Corner-to-corner observer paths on (tiled) navlab with 10 % unknown, 540 … 10⁶ cells."""
    import networkx  # noqa: F401  (imported before the clock starts)

    base = read_map(MAPS / "navlab.txt")
    contenders: dict[str, Callable[[np.ndarray, Cell, Cell], float | None]] = {
        m: (lambda k, s, t, m=m: getattr(shortest_path(k, s, t, method=m), "cost", None))
        for m in METHODS
    }
    contenders["scipy dijkstra"] = scipy_peer
    contenders["networkx"] = networkx_peer
    growth = {"scan": 1.5, "bidir-scan": 1.5}  # how time grows with cells, for skipping
    seconds: dict[str, list[float | None]] = {name: [] for name in contenders}
    costs: dict[str, list[float | None]] = {name: [] for name in contenders}
    last: dict[str, tuple[int, float]] = {}
    for rows, cols in shapes:
        truth = tiled(base, rows, cols)
        start, goal = free_corner(truth, False), free_corner(truth, True)
        known = with_unknown_patches(truth, 0.10, seed=rows, keep=[start, goal])
        for name, fn in contenders.items():
            if name in last:
                cells, took = last[name]
                estimate = took * (known.size / cells) ** growth.get(name, 1.15)
                if estimate > BUDGET_S:
                    seconds[name].append(None)
                    costs[name].append(None)
                    continue
            took, cost = _best_of(repeats, fn, known, start, goal)
            last[name] = (known.size, took)
            seconds[name].append(took)
            costs[name].append(cost)  # type: ignore[arg-type]
    table = Table(title="Observer path corner to corner (graph building included): ms")
    table.add_column("planner")
    for rows, cols in shapes:
        table.add_column(f"{rows * cols:,} cells", justify="right")
    for rows, cols in shapes:
        table.add_column(f"× scipy {rows * cols:,}", justify="right")
    for name in contenders:
        cells = ["skipped" if s is None else _ms(s) for s in seconds[name]]
        ratios = [
            "" if s is None or p is None else f"{s / p:.2f}"
            for s, p in zip(seconds[name], seconds["scipy dijkstra"], strict=True)
        ]
        table.add_row(name, *cells, *ratios)
    console.print(table)
    agree = all(
        c is None or ref is None or abs(c - ref) < 1e-6
        for name in contenders
        for c, ref in zip(costs[name], costs["scipy dijkstra"], strict=True)
    )
    console.print(f"all planners found the same cost as scipy: {'yes' if agree else 'NO'}")
    return {"cells": [r * c for r, c in shapes], "seconds": seconds, "costs": costs, "agree": agree}


def _ms(seconds: float) -> str:
    ms = 1e3 * seconds
    return f"{ms:.2f}" if ms < 10 else f"{ms:.1f}"


def _pairs_apart(
    free: np.ndarray, d: int, rng: np.random.Generator, count: int
) -> list[tuple[Cell, Cell]]:
    """Up to `count` random pairs of the given cells that are d apart (±1) in Manhattan terms."""
    pairs: list[tuple[Cell, Cell]] = []
    for _ in range(20 * count):
        start = free[rng.integers(len(free))]
        near = free[np.abs(np.abs(free - start).sum(axis=1) - d) <= 1]
        if len(near):
            goal = near[rng.integers(len(near))]
            pairs.append(((int(start[0]), int(start[1])), (int(goal[0]), int(goal[1]))))
            if len(pairs) == count:
                break
    return pairs


def auto_choice(console: Console, sides: list[int]) -> dict[str, object]:
    """How `auto` chooses: bidir-heap against scipy over endpoint distances and map sizes."""
    base = read_map(MAPS / "navlab.txt")
    rng = np.random.default_rng(7)
    distances = (4, 16, 64, 256)
    table = Table(title="auto: bidir-heap / csgraph ms by Manhattan distance (* = auto's pick)")
    table.add_column("cells", justify="right")
    for d in distances:
        table.add_column(f"d = {d}", justify="right")
    right = total = 0
    rows = []
    for side in sides:
        known = with_unknown_patches(tiled(base, side, side), 0.10, seed=side, keep=[])
        free = np.argwhere(arc_costs(known, "observer") > 0)
        cells_row: list[str] = []
        for d in distances:
            picks = _pairs_apart(free, d, rng, 5)
            if not picks:
                cells_row.append("")
                continue
            py = sc = 0.0
            for start, goal in picks:
                py += _best_of(3, shortest_path, known, start, goal, method="bidir-heap")[0]
                sc += _best_of(3, shortest_path, known, start, goal, method="csgraph")[0]
            choice = choose_method(known.size, start, goal)
            fastest = "bidir-heap" if py < sc else "csgraph"
            total += 1
            right += choice == fastest
            mark_py, mark_sc = ("*", "") if choice == "bidir-heap" else ("", "*")
            cells_row.append(
                f"{1e3 * py / len(picks):.2f}{mark_py} / {1e3 * sc / len(picks):.2f}{mark_sc}"
            )
            rows.append(
                {
                    "cells": known.size,
                    "d": d,
                    "bidir_heap_s": py / len(picks),
                    "csgraph_s": sc / len(picks),
                    "auto": choice,
                }
            )
        table.add_row(f"{known.size:,}", *cells_row)
    console.print(table)
    console.print(f"auto picked the faster of the two in {right} of {total} settings")
    return {"rows": rows, "right": right, "total": total}


def _paused(teams: list[Team], pause: float) -> list[float]:
    """Seconds per plan_step, each run once right after sleeping `pause` seconds."""
    times = []
    for team in teams:
        time.sleep(pause)
        times.append(_best_of(1, plan_step, team, Policy())[0])
    return times


def step_cycle(
    console: Console, big_side: int, big_steps: int, repeats: int, pauses: tuple[float, ...] = ()
) -> dict[str, object]:
    """The whole step (frontier, assignment, every path): navlab with the actor, and a big map."""
    rows: list[tuple[str, list[float]]] = []
    navlab = read_map(MAPS / "navlab.txt")
    mission = Scenario(navlab, ((3, 2), (5, 2), (7, 2)), actor=(1, 1), goal=(8, 14))
    teams = record_teams(mission, Policy(), 3000)
    for method in ("auto", "heap", "bidir-heap", "astar", "csgraph"):
        policy = Policy(method=method)
        rows.append((f"navlab, 3 obs + MA actor, {method}", _cycle_times(teams, policy, repeats)))
    for pause in pauses:  # a loop that sleeps between steps, as the coordinator process does
        rows.append((f"navlab, auto, one run after a {pause:g} s pause", _paused(teams, pause)))
    big = tiled(navlab, big_side, big_side)
    starts = tuple(
        (int(r), int(c))
        for r in np.linspace(3, big_side - 4, 5).astype(int)
        for c in np.linspace(3, big_side - 4, 4).astype(int)
    )
    starts = tuple(_nearest_free(big, cell) for cell in starts)
    big_teams = record_teams(Scenario(big, starts, name="big"), Policy(), big_steps)
    label = f"{big_side}×{big_side}, 20 obs, auto, every 10th of {len(big_teams)} steps"
    rows.append((label, _cycle_times(big_teams[::10], Policy(), 1)))
    table = Table(title=f"Full step cycle (C α=30): ms per step; paper: {PAPER_STEP_MS} ms")
    for head in ("setting", "steps", "median", "p90", "max"):
        table.add_column(head, justify="right" if head != "setting" else "left")
    out = {}
    for name, times in rows:
        ms = sorted(1e3 * t for t in times)
        p90 = ms[int(0.9 * (len(ms) - 1))]
        table.add_row(
            name, str(len(ms)), f"{statistics.median(ms):.3f}", f"{p90:.3f}", f"{ms[-1]:.3f}"
        )
        out[name] = {"median_ms": statistics.median(ms), "p90_ms": p90, "steps": len(ms)}
    console.print(table)
    return out


def _nearest_free(truth: np.ndarray, cell: Cell) -> Cell:
    free = np.argwhere(truth == 0)
    best = free[np.abs(free - np.asarray(cell)).sum(axis=1).argmin()]
    return int(best[0]), int(best[1])


def experiment_wall(console: Console) -> dict[str, object]:
    """The paper's whole exploration table (32 rows × 20 trials) over every core."""
    from seeingeye.commands.experiment import run_rows
    from sim.experiments import exploration_rows

    truth = read_map(MAPS / "navlab.txt")
    jobs = os.cpu_count() or 1
    t0 = time.perf_counter()
    run_rows(exploration_rows(), truth, "navlab", 20, 3000, jobs, console)
    wall = time.perf_counter() - t0
    console.print(f"exploration table, 32 rows × 20 trials on {jobs} cores: {wall:.1f} s wall")
    return {"seconds": wall, "jobs": jobs}


def bench(args: argparse.Namespace) -> int:
    console = Console()
    quick = args.quick
    repeats = 1 if quick else 3
    figures: dict[str, object] = {"machine": {"cpus": os.cpu_count()}}
    figures["table2"] = table2(console, repeats)
    shapes = [(20, 27), (100, 100)] + ([] if quick else [(316, 316), (1000, 1000)])
    figures["scaling"] = scaling(console, shapes, repeats)
    figures["auto"] = auto_choice(console, [27, 100] if quick else [27, 100, 400, 1000])
    figures["step_cycle"] = step_cycle(
        console,
        200 if quick else 1000,
        30 if quick else 300,
        repeats,
        () if quick else (0.01, 0.2),
    )
    if not quick:
        figures["experiment"] = experiment_wall(console)
    if args.json:
        write_json(args.json, figures)
    return 0
