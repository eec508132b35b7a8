"""`seeingeye bench arenas`: CP and OA against the paper's rules, on arenas nobody tuned on.

The arenas are generated (`sim/arenas.py`, three families) from seeds at or above `--seed`
(1000 unless told; CP's and OA's constants were tuned on seeds below 100), plus navlab. On
each, the paper's protocols run every row for 1 … `--max-observers` observers, paired start
by start:
- exploration: µN(CP) / min(µN of the best C over α, µN(NC)), the best chosen per arena;
- the actor: µNA(CP + OA) / min(µNA(C + MA), µNA(C + NMA)).
The table holds the geometric means of those ratios over the generated arenas, beside the
issue's targets, and navlab's own. With `--maps DIR`, the arenas are the map files of DIR (ours
or map_server `.yaml`), each trial's team deployed together from `--seed` (`sim.deploy`).
With `--plots`, η(n) of C, NC and CP and the actor's
distance to the goal over time for MA and OA (three observers, navlab).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from base.errors import InputError
from base.files import write_json
from base.mapfile import read_map
from base.mapserver import load_map
from seeingeye.commands.experiment import run_rows
from seeingeye.paths import MAPS
from sim.arenas import FAMILIES, generate
from sim.experiments import Row, Trial, actor_rows, exploration_rows
from sim.stepsim import REACHED

#: The issue's targets: exploration, by team size; the actor, at every size.
EXPLORATION_TARGET = {1: 0.90, 2: 0.90, 3: 0.85, 4: 0.85}
ACTOR_TARGET = 0.80


def _mean(trials: list[Trial], finished: str) -> float | None:
    done = [t.steps for t in trials if t.status == finished]
    return statistics.fmean(done) if done else None


def ratios(rows: list[Row], results: list[list[Trial]]) -> dict[int, dict[str, object]]:
    """Per team size: CP's exploration ratio and OA's actor ratio on one map, and how many of
    CP's and OA's trials did not finish."""
    out: dict[int, dict[str, object]] = {}
    for n in sorted({r.observers for r in rows}):
        mine = [(r, t) for r, t in zip(rows, results, strict=True) if r.observers == n]
        explore = {(r.algorithm, r.alpha): _mean(t, "explored") for r, t in mine if not r.actor}
        actor = {r.actor: _mean(t, REACHED) for r, t in mine if r.actor}
        best_c = min((v for (a, _), v in explore.items() if a == "C" and v), default=None)
        theirs = [v for v in (best_c, explore.get(("NC", None))) if v]
        cp = explore.get(("CP", None))
        paper_actor = [v for v in (actor.get("MA"), actor.get("NMA")) if v]
        oa = actor.get("OA")
        out[n] = {
            "exploration": cp / min(theirs) if cp and theirs else None,
            "actor": oa / min(paper_actor) if oa and paper_actor else None,
            "cp_unfinished": sum(
                t.status != "explored"
                for r, trials in mine
                if r.algorithm == "CP" and not r.actor
                for t in trials
            ),
            "oa_unfinished": sum(
                t.status != REACHED for r, trials in mine if r.actor == "OA" for t in trials
            ),
        }
    return out


def _geomean(values: list[float]) -> float | None:
    return math.exp(statistics.fmean(math.log(v) for v in values)) if values else None


def _rows(max_observers: int) -> list[Row]:
    """The exploration rows without EB (no rival here, and by far the slowest), and the
    actor's rows."""
    explore = [r for r in exploration_rows(max_observers) if r.algorithm != "EB"]
    return explore + actor_rows(max_observers)


def bench_arenas(args: argparse.Namespace) -> int:
    console = Console()
    jobs = args.jobs or os.cpu_count() or 1
    rows = _rows(args.max_observers)
    team = None
    if args.maps:  # the user's floors, each trial's team deployed together from --seed
        maps = user_maps(Path(args.maps), args.cell)
        team = args.seed
    else:
        maps = [
            (f"{family} {seed}", generate(family, seed))
            for family in FAMILIES
            for seed in range(args.seed, args.seed + args.arenas)
        ]
        maps.append(("navlab", read_map(MAPS / "navlab.txt")))
    per_map: dict[str, dict[int, dict[str, object]]] = {}
    navlab_results: list[list[Trial]] = []
    for i, (name, truth) in enumerate(maps, 1):
        trials = args.trials or 10
        console.print(f"[{i}/{len(maps)}] {name}: {len(rows)} rows × {trials} trials")
        results = run_rows(rows, truth, name, trials, args.max_steps, jobs, console, team)
        per_map[name] = ratios(rows, results)
        if name == "navlab":
            navlab_results = results
    sizes = sorted({r.observers for r in rows})
    generated = [name for name, _ in maps if name != "navlab"]
    which = (
        f"{len(generated)} maps of {args.maps}, teams deployed from seed {args.seed}"
        if args.maps
        else f"{len(generated)} generated arenas (seeds {args.seed}–"
        f"{args.seed + args.arenas - 1} of {', '.join(FAMILIES)}) and navlab"
    )
    table = Table(
        title=(
            f"CP and OA over the paper's best, {which}, {args.trials or 10} trials each: "
            "geometric mean of the per-arena ratio"
        )
    )
    for head in (
        "obs",
        "µN(CP) / min(best C, NC)",
        "target",
        "CP unfinished",
        "µNA(OA) / min(MA, NMA)",
        "target",
        "OA unfinished",
        "navlab: CP",
        "navlab: OA",
    ):
        table.add_column(head, justify="right")
    summary: dict[str, object] = {"seeds": [args.seed, args.seed + args.arenas - 1]}
    for n in sizes:
        ex = _geomean([v for m in generated if (v := per_map[m][n]["exploration"])])  # type: ignore[misc]
        ac = _geomean([v for m in generated if (v := per_map[m][n]["actor"])])  # type: ignore[misc]
        cp_left = sum(int(per_map[m][n]["cp_unfinished"]) for m in generated)  # type: ignore[call-overload]
        oa_left = sum(int(per_map[m][n]["oa_unfinished"]) for m in generated)  # type: ignore[call-overload]
        nav = per_map["navlab"][n] if "navlab" in per_map else {"exploration": None, "actor": None}
        summary[str(n)] = {
            "exploration": ex,
            "actor": ac,
            "cp_unfinished": cp_left,
            "oa_unfinished": oa_left,
            "navlab": nav,
        }
        table.add_row(
            str(n),
            _fmt(ex),
            f"≤ {EXPLORATION_TARGET.get(n, 0.85):.2f}",
            str(cp_left),
            _fmt(ac),
            f"≤ {ACTOR_TARGET:.2f}",
            str(oa_left),
            _fmt(nav["exploration"]),  # type: ignore[arg-type]
            _fmt(nav["actor"]),  # type: ignore[arg-type]
        )
    console.print(table)
    console.print("(ratios below 1: ours needs fewer steps; seeds below 100 are the tuning set)")
    if args.json:
        write_json(args.json, {"summary": summary, "per_map": per_map})
    if args.plots:
        if 3 not in sizes:
            raise InputError("--plots draws three observers' runs: use --max-observers 3 or more")
        for path in plot_beyond(rows, navlab_results, Path(args.plots)):
            console.print(f"wrote {path}")
    return 0


def user_maps(folder: Path, cell: float) -> list[tuple[str, np.ndarray]]:
    """Every map file of a folder (ours, `.txt`, and map_server `.yaml`), by name."""
    if not folder.is_dir():
        raise InputError(f"--maps {folder}: no such folder")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in (".txt", ".yaml", ".yml"))
    if not files:
        raise InputError(f"--maps {folder}: no map files (.txt, or map_server .yaml) in it")
    return [(p.stem, load_map(p, cell)) for p in files]


def _fmt(value: float | None) -> str:
    return "–" if value is None else f"{value:.2f}"


def plot_beyond(rows: list[Row], results: list[list[Trial]], folder: Path) -> list[Path]:
    """η(n) of C (α = 30), NC and CP, and the actor's mean distance to the goal (moves on the
    true map) over the steps for MA and OA: three observers on navlab."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"{folder}: cannot create: {err.strerror or err}") from err
    picked = {
        (r.algorithm, r.alpha, r.actor): t
        for r, t in zip(rows, results, strict=True)
        if r.observers == 3
    }
    written = []
    for name, curves, ylabel, what in (
        (
            "eta-cp.png",
            {"C (α = 30)": ("C", 30.0, None), "NC": ("NC", None, None), "CP": ("CP", None, None)},
            "η(n): explored cells [%]",
            "eta",
        ),
        (
            "actor-distance.png",
            {"C + MA": ("C", None, "MA"), "CP + OA": ("CP", None, "OA")},
            "the actor's distance to the goal [cells]",
            "distance",
        ),
    ):
        fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
        for label, key in curves.items():
            series = [getattr(t, what) for t in picked[key]]
            length = max(len(s) for s in series)
            held = np.array([list(s) + [s[-1]] * (length - len(s)) for s in series], dtype=float)
            ax.plot(held.mean(axis=0), label=label)
        ax.set_xlabel("step n")
        ax.set_ylabel(ylabel)
        ax.set_title("three observers on navlab, mean over the paper's starts")
        ax.grid(alpha=0.3)
        ax.legend()
        path = folder / name
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    return written
