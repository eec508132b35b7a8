"""The paper's Figures 4 and 5: mean η(n) and γ(n) of three observers for C (α = 30), NC, EB,
and CP beside them."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from base.errors import InputError
from sim.experiments import Row, Trial

FIGURE_ROWS = {
    (3, "C", 30.0): "C (α = 30)",
    (3, "NC", None): "NC",
    (3, "EB", None): "EB",
    (3, "CP", None): "CP",
}


def _mean_curve(curves: list[tuple[float, ...]], length: int, hold: bool) -> np.ndarray:
    """Average step by step; a finished run holds its last η (hold) or drops out (γ)."""
    table = np.full((len(curves), length), np.nan)
    for i, curve in enumerate(curves):
        values = np.asarray(curve[:length])
        table[i, : len(values)] = values
        if hold and len(values) < length:
            table[i, len(values) :] = values[-1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # steps where every run has ended
        return np.nanmean(table, axis=0)


def _running_mean(curve: np.ndarray, width: int) -> np.ndarray:
    """A centred running mean that skips missing steps and leaves them missing."""
    valid = np.isfinite(curve)
    kernel = np.ones(width)
    total = np.convolve(np.where(valid, curve, 0.0), kernel, mode="same")
    count = np.convolve(valid.astype(float), kernel, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(valid, total / count, np.nan)


def plot_exploration(rows: list[Row], results: list[list[Trial]], folder: str) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    chosen = [
        (FIGURE_ROWS[key], trials)
        for row, trials in zip(rows, results, strict=True)
        if (key := (row.observers, row.algorithm, row.alpha)) in FIGURE_ROWS
    ]
    if not chosen:
        raise InputError("--plot needs the 3-observer rows (use --max-observers 3 or more)")
    out = Path(folder)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"{folder}: cannot create: {err.strerror or err}") from err
    length = max(len(t.eta) for _, trials in chosen for t in trials)
    # EB runs far longer; the figures look at the span of the frontier-based runs, as the paper's
    span = max(len(t.eta) for label, trials in chosen if label != "EB" for t in trials) + 10
    written = []
    for name, what, hold, ylabel in (
        ("eta.png", "eta", True, "η(n): explored cells [%]"),
        ("gamma.png", "gamma", False, "γ(n): redundancy [%]"),
    ):
        fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
        for label, trials in chosen:
            curve = _mean_curve([getattr(t, what) for t in trials], length, hold)
            if not hold:  # γ jumps step to step; a 5-step running mean shows its trend
                curve = _running_mean(curve, 5)
            ax.plot(np.arange(len(curve)), curve, label=label, linewidth=1.4)
        ax.set_xlim(0, span)
        ax.set_xlabel("step n")
        ax.set_ylabel(ylabel)
        ax.set_title(f"three observers, mean of {len(chosen[0][1])} trials")
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        path = out / name
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    return written
