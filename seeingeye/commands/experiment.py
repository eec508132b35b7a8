"""`seeingeye experiment exploration|actor`: the paper's tables over the cores, beside its own."""

from __future__ import annotations

import argparse
import os
from concurrent.futures import ProcessPoolExecutor, as_completed

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn
from rich.table import Table

from base.errors import InputError
from base.files import write_json
from base.mapserver import load_map
from base.scenario import Scenario
from sim.arenas import SHAPE as NAVLAB_SHAPE
from sim.experiments import (
    Row,
    Trial,
    actor_rows,
    exploration_rows,
    paired,
    run_trial,
    summarise_actor,
    summarise_exploration,
)


def _work(job: tuple[int, int, Scenario, object, int]) -> tuple[int, int, Trial]:
    index, number, scenario, policy, max_steps = job
    return index, number, run_trial(scenario, policy, max_steps)  # type: ignore[arg-type]


def run_rows(
    rows: list[Row],
    truth,
    name: str,
    trials: int,
    max_steps: int,
    jobs: int,
    console: Console,
    team: int | None = None,
) -> list[list[Trial]]:
    """Every trial of every row, over `jobs` processes, with a progress bar; each row's trials
    in the order of their starts, so rows are paired trial by trial. `team`: each trial's team
    deployed together from that seed, instead of the paper's starts."""
    scenarios = [row.scenarios(truth, name, trials, team) for row in rows]
    for row_scenarios in scenarios:  # a start that does not fit the map: one line, no work
        for scenario in row_scenarios:
            scenario.check()
    work = [
        (i, k, scenario, row.policy(), max_steps)
        for i, (row, row_scenarios) in enumerate(zip(rows, scenarios, strict=True))
        for k, scenario in enumerate(row_scenarios)
    ]
    done: list[dict[int, Trial]] = [{} for _ in rows]
    columns = ("{task.description}", BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, console=console, transient=True) as progress:
        task = progress.add_task("trials", total=len(work))
        if jobs == 1:
            for job in work:
                i, k, trial = _work(job)
                done[i][k] = trial
                progress.advance(task)
        else:
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                futures = [pool.submit(_work, job) for job in work]
                for future in as_completed(futures):
                    i, k, trial = future.result()
                    done[i][k] = trial
                    progress.advance(task)
    return [[by_start[k] for k in sorted(by_start)] for by_start in done]


def _fmt(value: object, digits: int = 0) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return "–" if value != value else f"{value:.{digits}f}"
    return str(value)


def comparisons(rows: list[Row], summaries: list[dict]) -> Table:
    """Our rows against the paper's, start by start: the ratio of means and its 95 % interval."""
    table = Table(title="Paired by start: ours / the paper's (95 % bootstrap interval)")
    for head in ("obs", "ours", "against", "ratio", "95 % interval", "starts"):
        table.add_column(head, justify="right")
    for row, s in zip(rows, summaries, strict=True):
        for name, got in (s.get("paired") or {}).items():
            ours = row.algorithm if row.actor is None else f"{row.algorithm} + {row.actor}"
            if got is None:
                table.add_row(str(row.observers), ours, name, "–", "–", "0")
                continue
            lo, hi = got["ci95"]
            table.add_row(
                str(row.observers),
                ours,
                name,
                f"{got['ratio']:.2f}",
                f"{lo:.2f} – {hi:.2f}",
                str(got["pairs"]),
            )
    return table


def experiment(args: argparse.Namespace) -> int:
    if args.plot and args.which != "exploration":
        raise InputError("--plot draws the exploration figures; use it with 'exploration'")
    if args.plot and args.max_observers < 3:
        raise InputError("--plot draws three observers' runs: use --max-observers 3 or more")
    truth = load_map(args.map, args.cell)
    jobs = args.jobs or os.cpu_count() or 1
    console = Console()
    # the paper's starts on navlab's shape (a blocked one is then said), teams elsewhere
    starts = args.starts or ("paper" if truth.shape == NAVLAB_SHAPE else "team")
    if starts == "paper" and truth.shape != NAVLAB_SHAPE:
        raise InputError(
            f"{args.map}: the paper's starts fit only navlab's 20 × 27 floor; use --starts team"
        )
    if starts == "team" and not args.starts:
        console.print(f"{args.map}: not navlab's shape: each trial's team deployed together")
    team = args.seed if starts == "team" else None
    make_rows = exploration_rows if args.which == "exploration" else actor_rows
    rows = make_rows(args.max_observers, give_way=not args.no_give_way)
    for name in args.add:  # a plug-in's rows, beside the paper's and ours
        actor = None if args.which == "exploration" else "OA"
        rows += [
            Row(n, name, actor=actor, give_way=not args.no_give_way)
            for n in range(1, args.max_observers + 1)
        ]
    results = run_rows(rows, truth, args.map, args.trials, args.max_steps, jobs, console, team)
    if args.which == "exploration":
        summaries = [summarise_exploration(r, t) for r, t in zip(rows, results, strict=True)]
        how = f", teams deployed from seed {args.seed}" if team is not None else ""
        title = f"Exploration on {args.map} ({args.trials} trials per row{how})"
        heads = ["obs", "alg", "α", "µN", "σN", "Eη(50)", "N/LB", "stalled"]
        ours = ["mean_N", "std_N", "mean_eta50", "N_over_LB", "unfinished"]
        paper_heads = ["µN", "σN", "Eη(50)"]
    else:
        summaries = [summarise_actor(r, t) for r, t in zip(rows, results, strict=True)]
        where = (
            f"teams and goals deployed from seed {args.seed}"
            if team is not None
            else "goal ⟨9, 15⟩"
        )
        title = f"Actor on {args.map}, {where} ({args.trials} trials per row)"
        heads = ["obs", "alg", "actor", "µNA", "σNA", "µPA", "σPA", "NA/LB", "unfinished"]
        ours = ["mean_NA", "std_NA", "mean_PA", "std_PA", "NA_over_LB", "unfinished"]
        paper_heads = ["µNA", "σNA", "µPA", "σPA"]
    paired(rows, results, summaries)
    table = Table(title=title)
    for head in heads + [f"paper {h}" for h in paper_heads]:
        table.add_column(head, justify="right")
    for row, s in zip(rows, summaries, strict=True):
        setting = [str(row.observers), row.algorithm, str(row.actor)]
        if row.actor is None:
            setting = [str(row.observers), row.algorithm, _fmt(row.alpha)]
        paper = (row.paper() if team is None else None) or (None,) * len(paper_heads)
        digits = {"N_over_LB": 2, "NA_over_LB": 2}
        table.add_row(
            *setting, *(_fmt(s[k], digits.get(k, 0)) for k in ours), *(_fmt(p) for p in paper)
        )
    console.print(table)
    console.print(comparisons(rows, summaries))
    if args.json:
        write_json(args.json, summaries)
    if args.plot:
        from seeingeye.commands.figures import plot_exploration

        for path in plot_exploration(rows, results, args.plot):
            console.print(f"wrote {path}")
    return 0
