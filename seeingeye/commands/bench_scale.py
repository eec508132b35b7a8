"""`seeingeye bench scale`: what a step costs as the team and the map grow.

Two parts, measured in the same run:

- **The step simulator** (no bus), robots × map size on navlab tiled up (`sim.worlds.tiled`),
  the first `--steps` steps of an exploration from the left edge: wall time per step (the
  simulator's whole step: planning, moves, sensing), and the `map` message a step would put
  on the bus, encoded as it travels: the whole map every step (KnownMap v1's way, the same
  size as a keyframe) beside the keyframe-and-delta stream (`base.mapstream`).
- **Processes** (`seeingeye launch`, grid motion at speed 300, recorded), robots × map size,
  in both coordination modes: per step the messages and bytes on the bus (all of them, and the
  `map` announcement alone), the step latency (the last report of a step to the last command
  of the next, both as the recorder received them: one clock for both modes) median and p99,
  and the wall time per step.

- **Whole missions** in the step simulator, 20 observers to the end of exploration, the
  planning state kept (`coordinator.incremental`) and, up to 10⁵ cells, planned from scratch
  every step beside it: steps, wall time, the step's median, p99 and worst.

The defaults keep a run near twenty minutes on two cores; `--robots` and `--sides` pick
other rows (50 observers and 1000 × 1000 cells run through processes too, slowly), and
`--whole` the missions' map sides (`--whole 1000`: a million cells, some minutes).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from base.errors import InputError
from base.files import write_json
from base.grid import FREE, Cell
from base.mapfile import format_map, read_map
from base.mapstream import MapStream
from base.messages import KnownMap, encode
from base.policy import Policy
from base.scenario import Scenario
from coordinator.incremental import INCREMENTAL_CELLS
from coordinator.step import Team
from seeingeye.commands.bench_auction import _launch, _percentile, measure
from seeingeye.paths import ROOT
from sim.worlds import tiled

ROBOTS = (3, 6, 12, 20, 50)
SIDES = (32, 100, 316, 1000)  # 10³ … 10⁶ cells
PROCESS_ROBOTS = (3, 6, 12)
PROCESS_SIDES = (32, 100, 316)
MISSION_ROBOTS = (20,)
MISSION_SIDES = (100, 316)  # `--whole 316,1000` for the million-cell mission (~ minutes)
SCRATCH_CELLS = 100_000  # from-scratch whole missions beside the kept ones up to this size
QUICK = {"robots": (3, 6), "sides": (32, 100), "steps": 15, "whole": (32,)}
POLICY = Policy("C", 30.0, escape=True)  # as launch/scale-20.toml has it


def starts(truth: np.ndarray, count: int) -> list[Cell]:
    """`count` free cells from the left edge, column by column, none beside another."""
    chosen: list[Cell] = []
    for c in range(truth.shape[1]):
        for r in range(truth.shape[0]):
            if truth[r, c] != FREE:
                continue
            if all(max(abs(r - a), abs(c - b)) > 1 for a, b in chosen):
                chosen.append((r, c))
                if len(chosen) == count:
                    return chosen
    raise InputError(f"the map has no room for {count} observers apart")


def _world(side: int) -> np.ndarray:
    return tiled(read_map(ROOT / "maps" / "navlab.txt"), side, side)


def _step_walls(
    robots: int,
    side: int,
    steps: int,
    incremental: bool = True,
    watch: Callable[[int, Team], None] | None = None,
) -> tuple[list[float], str, float]:
    """One exploration in the step simulator: each step's wall time, the status, the total.
    `watch` sees each step's team, outside the steps' times."""
    from sim.stepsim import run

    truth = _world(side)
    walls: list[float] = []
    left = [time.perf_counter()]

    def on_step(step: int, team: Team, _plan: object) -> None:
        if step > 0:  # step 0 is the start: no step was simulated before it
            walls.append(time.perf_counter() - left[0])
        if watch is not None:
            watch(step, team)
        left[0] = time.perf_counter()

    began = time.perf_counter()
    done = run(
        Scenario(truth, starts(truth, robots), None, None),
        POLICY,
        max_steps=steps,
        on_step=on_step,
        incremental=incremental,
    )
    return walls, done.status, time.perf_counter() - began


def whole_mission(robots: int, side: int, incremental: bool = True) -> dict[str, object]:
    """A whole exploration in the step simulator, to its end."""
    walls, status, total = _step_walls(robots, side, 10**7, incremental)
    return {
        "status": status,
        "steps": len(walls),
        "wall_s": total,
        "step_ms": statistics.median(walls) * 1e3,
        "step_p99_ms": _percentile(walls, 0.99) * 1e3,
        "step_max_ms": max(walls) * 1e3,
    }


def simulated(robots: int, side: int, steps: int) -> dict[str, float]:
    """The first `steps` steps of one exploration in the step simulator."""
    stream = MapStream("bench")
    whole: list[int] = []
    deltas: list[int] = []
    changed: list[int] = []  # cells in each delta
    keyframes: list[bool] = []

    def watch(step: int, team: Team) -> None:
        known = team.known
        message = stream.message(step, known)
        deltas.append(len(encode(message)))
        keyframes.append(message.keyframe)
        if not message.keyframe:
            changed.append(len(message.cells))
        rows, cols = known.shape
        keyframe = KnownMap(step, "bench", 0, rows, cols, True, [], "?" * known.size)
        whole.append(len(encode(keyframe)))

    walls, _, _ = _step_walls(robots, side, steps, watch=watch)
    scratch, _, _ = _step_walls(robots, side, steps, incremental=False)
    return {
        "steps": len(walls),
        "wall_ms": statistics.median(walls) * 1e3,
        "scratch_ms": statistics.median(scratch) * 1e3,
        "wall_p99_ms": _percentile(walls, 0.99) * 1e3,
        "whole_bytes": statistics.fmean(whole),
        "delta_bytes": statistics.fmean(deltas),  # keyframes included, every KEYFRAME_EVERY
        "delta_median_bytes": statistics.median(
            b for b, m in zip(deltas, keyframes, strict=True) if not m
        ),
        "changed_cells": statistics.median(changed),
    }


def scale_launch_file(folder: Path, robots: int, side: int, steps: int) -> Path:
    """A launch file in `folder` (its map beside it): `robots` observers from the left edge
    of navlab tiled to side × side, C, grid motion, `steps` steps at most."""
    truth = _world(side)
    folder.mkdir(parents=True, exist_ok=True)
    map_path = folder / f"navlab-{side}.txt"
    if not map_path.exists():
        map_path.write_text("\n".join(format_map(truth)) + "\n")
    team = "".join(
        f'[[robot]]\nid = "obs{i + 1}"\nrole = "observer"\nstart = [{r + 1}, {c + 1}]\n\n'
        for i, (r, c) in enumerate(starts(truth, robots))
    )
    path = folder / f"scale-{robots}-{side}.toml"
    path.write_text(
        f'name = "scale-{robots}-{side}"\nmap = "{map_path.resolve()}"\n'
        'algorithm = "C"\nalpha = 30.0\n'
        f'escape = true\nmax_steps = {steps}\nworld = "grid"\nstep_time = 6.0\n\n{team}'
    )
    return path


def launched(folder: Path, robots: int, side: int, steps: int, mode: str) -> dict[str, object]:
    """One mission through processes, its first `steps` steps, measured from its recording."""
    out = folder / f"{robots}-{side}-{mode}.mcap"
    _launch(scale_launch_file(folder, robots, side, steps), mode, out)
    row = measure(out)
    out.unlink()
    return row


def _ints(text: str | None, default: tuple[int, ...]) -> tuple[int, ...]:
    if not text:
        return default
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"not a comma-separated list of whole numbers: {text!r}") from None
    if min(values) < 1:
        raise InputError(f"counts must be positive: {text!r}")
    return values


def _plot(sim: list[dict[str, object]], procs: list[dict[str, object]], folder: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (bytes_ax, latency_ax) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    sides = sorted({int(r["side"]) for r in sim})  # type: ignore[call-overload]
    for robots in sorted({int(r["robots"]) for r in sim}):  # type: ignore[call-overload]
        rows = [r for r in sim if r["robots"] == robots]
        bytes_ax.plot(
            [int(r["side"]) ** 2 for r in rows],  # type: ignore[call-overload]
            [r["delta_median_bytes"] for r in rows],
            marker="o",
            label=f"a delta (median), {robots} observers",
        )
    mean = {r["side"]: r["delta_bytes"] for r in sim}  # much the same for every team
    whole = {r["side"]: r["whole_bytes"] for r in sim}
    cells = [s * s for s in sides]
    bytes_ax.plot(cells, [mean[s] for s in sides], "k:", marker="+", label="the stream (mean)")
    bytes_ax.plot(cells, [whole[s] for s in sides], "k--", marker="x", label="the whole map")
    bytes_ax.set(xscale="log", yscale="log", xlabel="map cells", ylabel="bytes a step")
    bytes_ax.set_title("the map message (step simulator)")
    bytes_ax.legend(fontsize=7)
    for mode, style in (("coordinator", "-"), ("auction", ":")):
        for side in sorted({int(r["side"]) for r in procs}):  # type: ignore[call-overload]
            rows = [r for r in procs if r["mode"] == mode and r["side"] == side]
            if rows:
                latency_ax.plot(
                    [r["robots"] for r in rows],
                    [r["latency_p99_ms"] for r in rows],
                    style,
                    marker="o",
                    label=f"{mode}, {side} × {side}",
                )
    latency_ax.set(yscale="log", xlabel="observers", ylabel="step latency p99, ms")
    latency_ax.set_title("through processes (grid motion)")
    latency_ax.legend(fontsize=7)
    fig.tight_layout()
    path = Path(folder) / "bench-scale.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def simulator_table(robots: tuple[int, ...], sides: tuple[int, ...], steps: int) -> list[dict]:
    rows = []
    print(f"the step simulator, navlab tiled, C (α = 30), the first {steps} steps; per step:")
    print(
        f"{'observers':>9} {'cells':>9} {'wall ms':>8} {'p99':>7} {'scratch':>8} "
        f"{'whole map B':>12} {'stream B':>9} {'ratio':>6} {'a delta B':>10} {'cells':>6}"
    )
    for side in sides:
        for team in robots:
            row = {"robots": team, "side": side, **simulated(team, side, steps)}
            rows.append(row)
            print(
                f"{team:>9} {side * side:>9} {row['wall_ms']:>8.1f} {row['wall_p99_ms']:>7.1f} "
                f"{row['scratch_ms']:>8.1f} {row['whole_bytes']:>12.0f} {row['delta_bytes']:>9.0f} "
                f"{row['whole_bytes'] / row['delta_bytes']:>5.0f}× "
                f"{row['delta_median_bytes']:>10.0f} {row['changed_cells']:>6.0f}",
                flush=True,
            )
    return rows


def mission_table(robots: tuple[int, ...], sides: tuple[int, ...]) -> list[dict]:
    """Whole explorations, the planning state kept (as every mission loop keeps it from
    `INCREMENTAL_CELLS` on) and, up to `SCRATCH_CELLS`, planned from scratch every step."""
    rows = []
    print("whole explorations in the step simulator, navlab tiled, C (α = 30):")
    print(
        f"{'observers':>9} {'cells':>9} {'planning':>9} {'status':>9} {'steps':>6} "
        f"{'wall s':>7} {'step ms':>8} {'p99':>7} {'max':>7}"
    )
    for side in sides:
        for team in robots:
            for incremental in (True, False):
                if incremental and side * side < INCREMENTAL_CELLS:
                    continue  # no loop keeps a state there: the from-scratch row is the loop's
                if not incremental and side * side > SCRATCH_CELLS:
                    continue
                how = "kept" if incremental else "scratch"
                row = {"robots": team, "side": side, "planning": how}
                row |= whole_mission(team, side, incremental)
                rows.append(row)
                print(
                    f"{team:>9} {side * side:>9} {how:>9} {row['status']:>9} {row['steps']:>6} "
                    f"{row['wall_s']:>7.1f} {row['step_ms']:>8.1f} {row['step_p99_ms']:>7.1f} "
                    f"{row['step_max_ms']:>7.0f}",
                    flush=True,
                )
    return rows


def process_table(
    robots: tuple[int, ...],
    sides: tuple[int, ...],
    steps: int,
    modes: tuple[str, ...] = ("coordinator", "auction"),
) -> list[dict]:
    rows = []
    print(f"processes (launched, grid motion, speed 300, recorded), {steps} steps, per step:")
    print(
        f"{'observers':>9} {'cells':>9} {'mode':>12} {'msgs':>7} {'bytes':>9} {'map B':>8} "
        f"{'latency ms':>10} {'p99':>7} {'wall ms':>8}"
    )
    with tempfile.TemporaryDirectory(prefix="bench-scale-") as tmp:
        for side in sides:
            for team in robots:
                for mode in modes:
                    m = launched(Path(tmp), team, side, steps, mode)
                    med, p99 = m["latency_ms"]  # type: ignore[misc]
                    row = {
                        "robots": team,
                        "side": side,
                        "mode": mode,
                        "steps": m["steps"],
                        "messages": m["all"][0],  # type: ignore[index]
                        "bytes": m["all"][1],  # type: ignore[index]
                        "map_bytes": m["map"][1],  # type: ignore[index]
                        "latency_ms": med,
                        "latency_p99_ms": p99,
                        "wall_ms": m["wall_ms"],
                    }
                    rows.append(row)
                    print(
                        f"{team:>9} {side * side:>9} {mode:>12} {row['messages']:>7.1f} "
                        f"{row['bytes']:>9.0f} {row['map_bytes']:>8.0f} {med:>10.1f} "
                        f"{p99:>7.1f} {row['wall_ms']:>8.1f}",
                        flush=True,
                    )
    return rows


def bench_scale(args: argparse.Namespace) -> int:
    quick = args.quick
    steps = args.steps or (QUICK["steps"] if quick else 40)
    given = {"robots": args.robots, "sides": args.sides, "whole": args.whole}

    def counts(name: str, default: tuple[int, ...]) -> tuple[int, ...]:
        return _ints(given[name], QUICK[name] if quick else default)  # type: ignore[arg-type]

    whole = counts("whole", MISSION_SIDES)
    sides = counts("sides", SIDES) + counts("sides", PROCESS_SIDES) + whole
    if min(sides) < 8:
        raise InputError("map sides below 8 cells leave no room to explore")
    sim: list[dict] = []
    missions: list[dict] = []
    procs: list[dict] = []
    if args.only in (None, "simulator"):
        sim = simulator_table(counts("robots", ROBOTS), counts("sides", SIDES), steps)
    if args.only in (None, "missions"):
        print() if sim else None
        teams = _ints(args.robots, MISSION_ROBOTS) if args.only == "missions" else MISSION_ROBOTS
        missions = mission_table(teams, whole)
    if args.only in (None, "processes"):
        print() if sim or missions else None
        teams, sides = counts("robots", PROCESS_ROBOTS), counts("sides", PROCESS_SIDES)
        modes = (args.mode,) if args.mode else ("coordinator", "auction")
        procs = process_table(teams, sides, steps, modes)
    if args.plots:
        print(f"\nthe plot: {_plot(sim, procs, args.plots)}")
    if args.json:
        write_json(
            args.json, {"steps": steps, "simulator": sim, "missions": missions, "processes": procs}
        )
    return 0
