"""`seeingeye bench motion`: how well the robots follow their references, from recorded runs.

Runs the navlab mission through the launcher with physics and recording, once with a perfect
camera and once with ±2 mm pose noise, and reads back every robot's true poses
(`robot/<id>/truth`, or the perfect camera's), its control samples (`robot/<id>/drive`) and its
commands. Per robot and step: the largest distance of the true centre from the step's reference
segment (from the measured start to the commanded cell's centre; target ≤ 2 cm), whether the
centre ever left the union of the current and the next cell, and the error at the step's end
(target ≤ 1 cm). Then seven agents at Tc = 50 ms of wall time (the paper ran 0.2 s) for the
control loop's lateness (target p99 ≤ 10 ms). `--plots DIR` draws the paper's Figures 12–14 from
the noisy run: reference and true trajectory, θ over time, the end errors.
"""

from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import sys
import tempfile
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from base.files import write_json
from base.floor import cell_at, centre
from base.messages import Command, Drive, MessageError, Pose, decode, kind_of
from seeingeye.paths import ROOT

NOISE = 0.002


@dataclass
class Tracking:
    """The figures of one recorded run."""

    off_segment: list[float] = field(default_factory=list)  # metres, per robot-step
    end_error: list[float] = field(default_factory=list)  # metres, per robot-step that moved
    outside: int = 0  # robot-steps whose true centre left the current ∪ next cell
    late: list[float] = field(default_factory=list)  # wall seconds, per control sample
    steps: int = 0
    trajectories: dict[str, list[tuple[float, float, float, float]]] = field(
        default_factory=dict
    )  # robot → (t, x, y, θ) true poses
    references: dict[str, list[tuple[tuple[float, float], tuple[float, float]]]] = field(
        default_factory=dict
    )


def _segment_distance(
    p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]
) -> float:
    dx, dy = b[0] - a[0], b[1] - a[1]
    length2 = dx * dx + dy * dy
    t = 0.0
    if length2 > 0:
        t = max(0.0, min(1.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / length2))
    return math.hypot(p[0] - a[0] - t * dx, p[1] - a[1] - t * dy)


def read_run(path: Path, wall_tc: float) -> Tracking:
    """Reads a recording's truth, drive and command channels into per-step figures."""
    from mcap.reader import make_reader

    truth: dict[str, list[tuple[float, float, float, float]]] = defaultdict(list)
    camera: dict[str, list[tuple[float, float, float, float]]] = defaultdict(list)
    drives: dict[tuple[str, int], list[Drive]] = defaultdict(list)
    goals: dict[tuple[str, int], tuple[int, int]] = {}
    out = Tracking()
    with path.open("rb") as f:  # the raw copies: the messages exactly as they travelled
        for _, channel, message in make_reader(f).iter_messages():
            topic = channel.topic
            if not topic.startswith("raw/robot/") or (kind := kind_of(topic[4:])) is None:
                continue
            try:
                m = decode(message.data, kind)
            except MessageError:
                continue
            if isinstance(m, Pose) and topic.endswith("/truth"):
                truth[m.robot].append((m.stamp, m.x, m.y, m.theta))
            elif isinstance(m, Pose):  # the truth itself when the camera is perfect
                camera[m.robot].append((m.stamp, m.x, m.y, m.theta))
            elif isinstance(m, Drive):
                drives[m.robot, m.step].append(m)
                out.late.append(m.late)
            elif isinstance(m, Command):
                goals[m.robot, m.step] = m.cell
    truth = truth or camera  # no truth channel: the world's camera had no noise
    for poses in truth.values():
        poses.sort()
    out.trajectories = dict(truth)
    for (robot, step), samples in sorted(drives.items()):
        samples.sort(key=lambda d: d.k)
        if samples[0].k != 0 or (robot, step) not in goals:
            continue  # the recorder joined late, or the command was not recorded
        goal_cell = goals[robot, step]
        start = (samples[0].x_ref, samples[0].y_ref)
        goal = centre(goal_cell)
        t0, t1 = samples[0].stamp, samples[-1].stamp + wall_tc
        window = [p for p in truth[robot] if t0 <= p[0] <= t1]
        after = [p for p in truth[robot] if p[0] >= t1 + wall_tc]
        if not window or not after:
            continue
        out.steps += 1
        out.references.setdefault(robot, []).append((start, goal))
        out.off_segment.append(max(_segment_distance((x, y), start, goal) for _, x, y, _ in window))
        allowed = {cell_at(*start), goal_cell}
        out.outside += any(cell_at(x, y) not in allowed for _, x, y, _ in window)
        if cell_at(*start) != goal_cell:
            _, x, y, _ = after[0]
            out.end_error.append(math.hypot(x - goal[0], y - goal[1]))
    return out


def _launch(toml: Path, record: Path) -> str:
    done = subprocess.run(
        [sys.executable, "-m", "seeingeye", "launch", str(toml), "--record", str(record)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=900,
    )
    summary = [line for line in done.stdout.splitlines() if line.startswith("mission ")]
    return summary[-1] if summary else f"no summary (exit {done.returncode})"


def _variant(source: Path, folder: Path, name: str, **settings: object) -> Path:
    """A copy of a shipped launch file with top-level settings changed."""
    from base.launchfile import with_settings

    path = folder / f"{name}.toml"
    path.write_text(with_settings(source, **settings), encoding="utf-8")
    return path


def _p(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else math.nan


def bench_motion(args: argparse.Namespace) -> int:
    args.speed = args.speed or 15.0
    figures: dict[str, object] = {}
    with tempfile.TemporaryDirectory(prefix="bench-motion-") as tmp:
        folder = Path(tmp)
        navlab = ROOT / "launch" / "navlab-paper.toml"
        runs = {}
        for label, noise in (("perfect camera", 0.0), (f"±{1e3 * NOISE:g} mm poses", NOISE)):
            toml = _variant(navlab, folder, f"navlab-{noise}", pose_noise=noise, speed=args.speed)
            record = folder / f"navlab-{noise}.mcap"
            summary = _launch(toml, record)
            runs[label] = read_run(record, 0.2 / args.speed)
            print(f"{label}: {summary}", flush=True)
            if noise and args.plots:
                plots(runs[label], Path(args.plots))
        print()
        wall_tc = 200 / args.speed
        header = f"{f'navlab, physics, speed {args.speed:g}':<34}" + "".join(
            f"{label:>22}" for label in runs
        )
        print(header + f"{'target':>14}")
        rows = [
            ("robot-steps measured", lambda t: f"{t.steps}", ""),
            ("off the reference, median (cm)", lambda t: f"{100 * _median(t.off_segment):.2f}", ""),
            ("off the reference, worst (cm)", lambda t: f"{100 * _max(t.off_segment):.2f}", "≤ 2"),
            ("outside current ∪ next cell", lambda t: f"{t.outside}", "0"),
            ("end-of-step error, median (cm)", lambda t: f"{100 * _median(t.end_error):.2f}", ""),
            ("end-of-step error, worst (cm)", lambda t: f"{100 * _max(t.end_error):.2f}", "≤ 1"),
            (
                f"loop lateness p99 (ms), Tc {wall_tc:.1f} ms",
                lambda t: f"{1e3 * _p(t.late, 0.99):.2f}",
                "",
            ),
        ]
        for name, cell, target in rows:
            print(
                f"{name:<34}" + "".join(f"{cell(t):>22}" for t in runs.values()) + f"{target:>14}"
            )
        for label, t in runs.items():
            figures[label] = {
                "steps": t.steps,
                "off_segment_m": t.off_segment,
                "end_error_m": t.end_error,
                "outside": t.outside,
                "late_s": t.late,
            }
        # seven agents at Tc = 50 ms of wall time: 0.2 s of world time at speed 4
        seven = _variant(
            ROOT / "launch" / "navlab-6.toml",
            folder,
            "seven",
            speed=4.0,
            max_steps=args.steps or 15,
        )
        record = folder / "seven.mcap"
        summary = _launch(seven, record)
        late = read_run(record, 0.05).late
        print(
            f"\n7 agents, Tc = 50 ms wall, {len(late)} control samples ({summary}): lateness "
            f"median {1e3 * _median(late):.2f} ms, p99 {1e3 * _p(late, 0.99):.2f} ms, "
            f"worst {1e3 * _max(late):.2f} ms (target p99 ≤ 10 ms; the paper: Tc = 0.2 s kept "
            "with up to 7 robots)"
        )
        figures["seven_agents_late_s"] = late
    if args.json:
        write_json(args.json, figures)
    return 0


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else math.nan


def _max(values: list[float]) -> float:
    return max(values) if values else math.nan


def plots(run: Tracking, folder: Path) -> None:
    """The paper's Figures 12–14, from one run: trajectories, θ(t), end errors."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    folder.mkdir(parents=True, exist_ok=True)
    robot = sorted(run.trajectories)[0]
    poses = run.trajectories[robot]
    fig, ax = plt.subplots(figsize=(7, 5))
    for i, (a, b) in enumerate(run.references.get(robot, [])):
        ax.plot(
            [a[1], b[1]],
            [a[0], b[0]],
            color="tab:orange",
            lw=2,
            label="reference" if i == 0 else None,
        )
    ax.plot(
        [p[2] for p in poses], [p[1] for p in poses], color="tab:blue", lw=0.8, label="true centre"
    )
    ax.set_xlabel("y (m, along columns)")
    ax.set_ylabel("x (m, along rows)")
    ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3)
    ax.legend()
    ax.set_title(f"{robot}: reference segments and true trajectory (cf. Figures 12–13)")
    fig.savefig(folder / "trajectory.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 3))
    t0 = poses[0][0] if poses else 0.0
    heading = np.degrees(np.unwrap([p[3] for p in poses])) if poses else []
    ax.plot([p[0] - t0 for p in poses], heading, lw=0.8)
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("θ (degrees)")
    ax.grid(True, lw=0.3)
    ax.set_title(f"{robot}: heading over the mission (cf. Figure 14)")
    fig.savefig(folder / "heading.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.hist([100 * e for e in run.end_error], bins=30)
    ax.axvline(1.0, color="tab:red", lw=1, label="target 1 cm")
    ax.set_xlabel("end-of-step error (cm)")
    ax.set_ylabel("robot-steps")
    ax.legend()
    fig.savefig(folder / "end-errors.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    print(f"plots: {folder}/trajectory.png, heading.png, end-errors.png")
