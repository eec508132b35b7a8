"""The paper's two experiments (SPEC §5): trial protocols, its published tables, our summaries."""

from __future__ import annotations

import statistics
from dataclasses import dataclass

import numpy as np

from base.grid import Cell
from base.policy import Policy
from base.scenario import Scenario
from sim.bounds import actor_bound, exploration_bound, move_distances
from sim.stepsim import REACHED, Run, run

GOAL: Cell = (8, 14)  # ⟨9, 15⟩
ALPHAS = (1, 10, 20, 30, 40, 50)
ACTOR_ALPHA = 30.0  # the paper does not say which C drove the observers in §5.2
ETA_STEP = 50
PAPER_METHOD = "bidir-heap"

#: SPEC §5.1: (observers, algorithm, α or None) → (µN, σN, Eη(50)).
PAPER_EXPLORATION: dict[tuple[int, str, float | None], tuple[float, float, float]] = {}
_rows = """
1 342 23 21 307 17 25 272 14 26 273 15 26 273 13 26 273 13 26 293 5 22 433 23 28
2 182 14 46 151 18 51 151 14 51 145 13 50 148 12 50 149 14 51 162 18 50 349 85 39
3 110 12 67 109 13 71 107 15 72 110 11 73 108 12 69 103 15 69 114 10 54 195 49 64
4 84 14 79 86 18 83 78 10 84 78 10 84 85 17 86 83 14 85 86 5 74 160 58 72
"""
for _line in _rows.split("\n"):
    if not _line.strip():
        continue
    _n, *_v = (int(x) for x in _line.split())
    _keys = [("C", float(a)) for a in ALPHAS] + [("NC", None), ("EB", None)]
    for _i, (_alg, _alpha) in enumerate(_keys):
        PAPER_EXPLORATION[(_n, _alg, _alpha)] = (_v[3 * _i], _v[3 * _i + 1], _v[3 * _i + 2])

#: SPEC §5.2: (observers, actor policy) → (µNA, σNA, µPA, σPA).
PAPER_ACTOR: dict[tuple[int, str], tuple[float, float, float, float]] = {
    (1, "NMA"): (145, 33, 41, 22),
    (1, "MA"): (116, 42, 55, 12),
    (2, "NMA"): (109, 34, 28, 13),
    (2, "MA"): (91, 29, 59, 19),
    (3, "NMA"): (92, 26, 27, 11),
    (3, "MA"): (80, 21, 58, 18),
    (4, "NMA"): (86, 19, 28, 11),
    (4, "MA"): (75, 16, 56, 13),
}


def exploration_starts(observers: int) -> list[tuple[Cell, ...]]:
    """The 20 trials of §5.1: observer i at ⟨1 + 2i + j1, j2⟩, j1 = 1..10, j2 ∈ {2, 26}.

    Ordered j1 first, alternating sides, so the first K trials stay balanced.
    """
    return [
        tuple((2 * i + j1, j2 - 1) for i in range(1, observers + 1))
        for j1 in range(1, 11)
        for j2 in (2, 26)
    ]


def actor_starts(observers: int) -> list[tuple[tuple[Cell, ...], Cell]]:
    """The 20 trials of §5.2: observers at ⟨1 + 2i + j1, j2⟩, j2 ∈ {3, 25}; actor beside."""
    trials = []
    for j1 in range(1, 11):
        for j2, actor_col in ((3, 2), (25, 26)):
            starts = tuple((2 * i + j1, j2 - 1) for i in range(1, observers + 1))
            trials.append((starts, (j1, actor_col - 1)))
    return trials


@dataclass(frozen=True)
class Row:
    """One line of a results table: a setting and the runs it needs."""

    observers: int
    algorithm: str
    alpha: float | None = None
    actor: str | None = None
    give_way: bool = True

    def policy(self) -> Policy:
        """The paper plans with version 4 (two clouds, two heaps) in both experiments; fixing
        it keeps the tables independent of `auto`'s calibration (planners tie differently)."""
        if self.actor is not None:
            return Policy(
                algorithm=self.algorithm,
                alpha=ACTOR_ALPHA,
                actor=self.actor,
                method=PAPER_METHOD,
                give_way=self.give_way,
            )
        return Policy(
            algorithm=self.algorithm,
            alpha=self.alpha or 0.0,
            method=PAPER_METHOD,
            give_way=self.give_way,
        )

    def label(self) -> str:
        if self.actor is not None:
            return f"{self.observers} obs, {self.algorithm} + {self.actor}"
        alpha = "" if self.alpha is None else f" α={self.alpha:g}"
        return f"{self.observers} obs, {self.algorithm}{alpha}"

    def scenarios(
        self, truth: np.ndarray, name: str, trials: int = 20, team: int | None = None
    ) -> list[Scenario]:
        """The row's trials: the paper's fixed starts, or with `team` (a seed) a team
        deployed together on any floor, trial k's drawn from (team, k) (`sim.deploy`): rows of
        the same team size share their starts, so they pair trial by trial."""
        if team is not None:
            from sim.deploy import team_starts

            placed = [
                team_starts(truth, self.observers, (team, k), actor=self.actor is not None)
                for k in range(trials)
            ]
            return [
                Scenario(truth, t.observers, actor=t.actor, goal=t.goal, name=name) for t in placed
            ]
        if self.actor is None:
            starts = exploration_starts(self.observers)[:trials]
            return [Scenario(truth, s, name=name) for s in starts]
        return [
            Scenario(truth, s, actor=a, goal=GOAL, name=name)
            for s, a in actor_starts(self.observers)[:trials]
        ]

    def paper(self) -> tuple[float, ...] | None:
        """The paper's figures for this row, if it published any."""
        if self.actor is not None:
            return PAPER_ACTOR.get((self.observers, self.actor))
        return PAPER_EXPLORATION.get((self.observers, self.algorithm, self.alpha))


def exploration_rows(max_observers: int = 4, give_way: bool = True) -> list[Row]:
    rows = []
    for n in range(1, max_observers + 1):
        rows += [Row(n, "C", float(a), give_way=give_way) for a in ALPHAS]
        rows += [Row(n, alg, give_way=give_way) for alg in ("NC", "EB", "CP")]
    return rows


def actor_rows(max_observers: int = 4, give_way: bool = True) -> list[Row]:
    return [
        Row(n, alg, actor=a, give_way=give_way)
        for n in range(1, max_observers + 1)
        for alg, a in (("C", "NMA"), ("C", "MA"), ("CP", "OA"))
    ]


@dataclass(frozen=True)
class Trial:
    """What one run contributes to a table (small, so it crosses process boundaries cheaply)."""

    status: str
    steps: int
    eta50: float
    actor_moves: int
    eta: tuple[float, ...]
    gamma: tuple[float, ...]
    bound: int | None = None  # the lower bound on N for this map and start (sim/bounds.py)
    distance: tuple[int, ...] = ()  # the actor's path length to the goal, step by step


def lower_bound(scenario: Scenario) -> int | None:
    """No algorithm finishes this scenario in fewer steps (None: it cannot be finished)."""
    if scenario.actor is None or scenario.goal is None:
        return exploration_bound(scenario.truth, scenario.observers).value
    try:
        return actor_bound(scenario.truth, scenario.observers, scenario.actor, scenario.goal).value
    except ValueError:
        return None


def run_trial(scenario: Scenario, policy: Policy, max_steps: int) -> Trial:
    r: Run = run(scenario, policy, max_steps=max_steps)
    distance: tuple[int, ...] = ()
    if scenario.actor is not None and scenario.goal is not None:
        to_goal = move_distances(scenario.truth, [scenario.goal])[0]
        to_goal[~np.isfinite(to_goal)] = -1
        distance = tuple(int(to_goal[p["actor"]]) for p in r.positions)
    return Trial(
        r.status,
        r.steps,
        r.eta_at(ETA_STEP),
        r.actor_moves,
        tuple(r.eta),
        tuple(r.gamma),
        lower_bound(scenario),
        distance,
    )


def _mean_std(values: list[float]) -> tuple[float | None, float | None]:
    """Mean and sample standard deviation; None for both when no trial finished."""
    if not values:
        return None, None
    std = statistics.stdev(values) if len(values) > 1 else 0.0
    return statistics.fmean(values), std


def over_bound(done: list[Trial]) -> float | None:
    """The mean of N / LB over the finished trials (1: no algorithm could do better)."""
    ratios = [t.steps / t.bound for t in done if t.bound]
    return statistics.fmean(ratios) if ratios else None


def paired_ratio(
    ours: list[Trial], theirs: list[Trial], finished: str, draws: int = 2000, seed: int = 0
) -> dict[str, object] | None:
    """µN(ours) / µN(theirs) over the starts both finished (the rows are paired start by
    start), with a 95 % bootstrap interval: the starts drawn again with replacement."""
    pairs = [
        (a.steps, b.steps)
        for a, b in zip(ours, theirs, strict=True)
        if a.status == finished and b.status == finished
    ]
    if not pairs:
        return None
    table = np.asarray(pairs, dtype=float)
    picks = np.random.default_rng(seed).integers(0, len(table), size=(draws, len(table)))
    sums = table[picks].sum(axis=1)
    ratios = sums[:, 0] / sums[:, 1]
    lo, hi = np.percentile(ratios, [2.5, 97.5])
    ratio = table[:, 0].sum() / table[:, 1].sum()
    return {"ratio": float(ratio), "ci95": [float(lo), float(hi)], "pairs": len(pairs)}


def paired(rows: list[Row], results: list[list[Trial]], summaries: list[dict]) -> None:
    """Into every CP (exploration) or OA (actor) row's summary, its paired ratios against the
    paper's rows of the same team: the best C over α and NC, or MA and NMA."""
    for row, trials, summary in zip(rows, results, summaries, strict=True):
        if row.algorithm != "CP":
            continue
        same = [
            (r, t, s)
            for r, t, s in zip(rows, results, summaries, strict=True)
            if r.observers == row.observers and r.algorithm != "CP"
        ]
        against: dict[str, list[Trial]] = {}
        if row.actor is None:
            cs = [(s["mean_N"], r, t) for r, t, s in same if r.algorithm == "C" and s["mean_N"]]
            if cs:
                _, best, best_trials = min(cs, key=lambda c: c[0])
                against[f"C α={best.alpha:g}"] = best_trials
            against.update({r.algorithm: t for r, t, _ in same if r.algorithm == "NC"})
            finished = "explored"
        else:
            against.update({str(r.actor): t for r, t, _ in same if r.actor in ("MA", "NMA")})
            finished = REACHED
        summary["paired"] = {
            name: paired_ratio(trials, theirs, finished) for name, theirs in against.items()
        }


def summarise_exploration(row: Row, trials: list[Trial]) -> dict[str, object]:
    """The JSON row of §5.1; trials that did not finish are counted, not averaged in."""
    done = [t for t in trials if t.status == "explored"]
    mean_n, std_n = _mean_std([t.steps for t in done])
    return {
        "observers": row.observers,
        "algorithm": row.algorithm,
        "alpha": row.alpha,
        "actor": None,
        "mean_N": mean_n,
        "std_N": std_n,
        "mean_eta50": statistics.fmean(t.eta50 for t in trials),
        "N_over_LB": over_bound(done),
        "trials": len(trials),
        "unfinished": len(trials) - len(done),
    }


def summarise_actor(row: Row, trials: list[Trial]) -> dict[str, object]:
    """The JSON row of §5.2; NA and PA over the trials where the actor reached the goal."""
    done = [t for t in trials if t.status == REACHED]
    mean_na, std_na = _mean_std([t.steps for t in done])
    mean_pa, std_pa = _mean_std([t.actor_moves for t in done])
    return {
        "observers": row.observers,
        "algorithm": row.algorithm,
        "actor": row.actor,
        "mean_NA": mean_na,
        "std_NA": std_na,
        "mean_PA": mean_pa,
        "std_PA": std_pa,
        "NA_over_LB": over_bound(done),
        "trials": len(trials),
        "unfinished": len(trials) - len(done),
    }
