"""`seeingeye bench auction`: the auction beside the coordinator, measured in the same run.

Both modes run the same missions (navlab with 1, 3 and 6 observers, the paper's rules: C with
α = 30 and MA) through `seeingeye launch` (grid motion at speed 300, so the
figures are the protocol's, not the wheels'), each recorded; from every recording:

- messages and bytes on the bus per step: the coordination protocol (commands, reports, and
  the auction's states), the announcements (map, plan, mission), and everything (poses too);
- wall time per step: from the first step's last command to the last step's;
- step latency: from the last first report of a step reaching the recorder to the last command
  of the next step reaching it (the same clock for both modes);
- µN on the paper's exploration protocol (§5.1's starts, no actor, C with α = 30), in both
  modes and in the step simulator: the auction is the same algorithm, so N must agree.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

from mcap.reader import make_reader

from base.files import write_json
from base.launchfile import with_settings
from seeingeye.paths import ROOT

TEAMS = {1: "navlab-1.toml", 3: "navlab-paper.toml", 6: "navlab-6.toml"}
#: The teams run the paper's rules, as the auction's figures have always been measured (the
#: shipped navlab-1 and navlab-6 run ours).
PAPER_RULES = {"algorithm": "C", "alpha": 30.0, "actor": "MA"}
PROTOCOL = ("robot/*/cmd", "robot/*/report", "robot/*/bids")
ANNOUNCEMENTS = ("map", "plan", "mission")


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def _kind(key: str) -> str:
    parts = key.split("/")
    if parts[0] == "robot" and len(parts) == 3:
        return f"robot/*/{parts[2]}"
    return parts[0]


def _launch(launch_file: Path, mode: str, out: Path) -> str:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "seeingeye",
            "launch",
            str(launch_file),
            "--world",
            "grid",
            "--speed",
            "300",
            "--coordination",
            mode,
            "--record",
            str(out),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=900,
    )
    if done.returncode not in (0, 1):
        raise RuntimeError(f"{launch_file.name} ({mode}) failed:\n{done.stdout[-1500:]}")
    return done.stdout


def measure(path: Path) -> dict[str, object]:
    """The per-step traffic and latency of one recorded mission."""
    messages: Counter[str] = Counter()
    size: Counter[str] = Counter()
    reports: dict[int, dict[str, int]] = {}
    commands: dict[int, int] = {}
    with path.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            if not channel.topic.startswith("raw/"):
                continue
            relative = channel.topic[4:]
            kind = _kind(relative)
            if kind == "log":
                continue  # our own log lines, not the system's traffic
            messages[kind] += 1
            size[kind] += len(message.data)
            if kind in ("robot/*/cmd", "robot/*/report"):
                import msgpack

                body = msgpack.unpackb(message.data)
                step = body.get("step")
                if kind == "robot/*/report":
                    reports.setdefault(step, {}).setdefault(body["robot"], message.log_time)
                else:
                    commands[step] = max(commands.get(step, 0), message.log_time)
    steps = max(commands) if commands else 0
    latency = [
        (commands[k] - max(reports[k - 1].values())) / 1e6
        for k in sorted(commands)
        if k >= 2 and k - 1 in reports
    ]

    def per_step(kinds: tuple[str, ...] | None) -> tuple[float, float]:
        chosen = [k for k in messages if kinds is None or k in kinds]
        count = sum(messages[k] for k in chosen)
        return count / max(steps, 1), sum(size[k] for k in chosen) / max(steps, 1)

    return {
        "steps": steps,
        "protocol": per_step(PROTOCOL),
        "announcements": per_step(ANNOUNCEMENTS),
        "map": per_step(("map",)),
        "all": per_step(None),
        "wall_ms": (commands[steps] - commands[min(commands)]) / 1e6 / max(steps - min(commands), 1)
        if commands
        else 0.0,
        "latency_ms": (statistics.median(latency), _percentile(latency, 0.99))
        if latency
        else (0.0, 0.0),
    }


def _exploration_file(folder: Path, starts: tuple[tuple[int, int], ...], trial: int) -> Path:
    robots = "".join(
        f'[[robot]]\nid = "obs{i + 1}"\nrole = "observer"\nstart = [{r + 1}, {c + 1}]\n'
        for i, (r, c) in enumerate(starts)
    )
    text = (
        f'name = "exploration-{len(starts)}-{trial}"\nmap = "{ROOT / "maps" / "navlab.txt"}"\n'
        f'algorithm = "C"\nalpha = 30.0\nmax_steps = 600\n{robots}'
    )
    path = folder / f"exploration-{len(starts)}-{trial}.toml"
    path.write_text(text)
    return path


def bench_auction(args: argparse.Namespace) -> int:
    from base.mapfile import read_map
    from base.policy import Policy
    from base.scenario import Scenario
    from sim.experiments import exploration_starts
    from sim.stepsim import run

    teams = [1, 3] if args.quick else list(TEAMS)
    trials = 1 if args.quick else args.trials or 4
    figures: dict[str, object] = {"teams": {}, "exploration": {}}
    with tempfile.TemporaryDirectory(prefix="bench-auction-") as tmp:
        folder = Path(tmp)
        print("the navlab mission, grid motion at speed 300, recorded; per step:")
        header = (
            f"{'observers':>9} {'mode':>12} {'steps':>6} {'protocol msgs':>14} {'bytes':>8} "
            f"{'announce msgs':>14} {'all msgs':>9} {'all bytes':>10} {'latency ms':>16}"
        )
        print(header)
        for team in teams:
            rows = {}
            team_file = folder / f"team-{team}.toml"
            team_file.write_text(with_settings(ROOT / "launch" / TEAMS[team], **PAPER_RULES))
            for mode in ("coordinator", "auction"):
                out = folder / f"{team}-{mode}.mcap"
                _launch(team_file, mode, out)
                row = measure(out)
                rows[mode] = row
                p, a, e = row["protocol"], row["announcements"], row["all"]
                med, p99 = row["latency_ms"]
                print(
                    f"{team:>9} {mode:>12} {row['steps']:>6} {p[0]:>14.1f} {p[1]:>8.0f} "
                    f"{a[0]:>14.1f} {e[0]:>9.1f} {e[1]:>10.0f} {med:>7.2f} p99 {p99:>5.2f}",
                    flush=True,
                )
                out.unlink()
            figures["teams"][str(team)] = rows  # type: ignore[index]
        truth = read_map(ROOT / "maps" / "navlab.txt")
        policy = Policy("C", 30.0, escape=True)  # as a launch file has it
        print(f"\nµN on §5.1's exploration protocol (navlab, C, α = 30, {trials} trials a team):")
        print(f"{'observers':>9} {'step sim':>9} {'coordinator':>12} {'auction':>9} {'same N':>7}")
        for team in [1, 3]:
            ns: dict[str, list[int]] = {"alone": [], "coordinator": [], "auction": []}
            for trial, starts in enumerate(exploration_starts(team)[:trials]):
                alone = run(Scenario(truth, starts, None, None), policy, max_steps=600)
                ns["alone"].append(alone.steps)
                launch_file = _exploration_file(folder, starts, trial)
                for mode in ("coordinator", "auction"):
                    out = folder / f"x-{mode}.mcap"
                    _launch(launch_file, mode, out)
                    ns[mode].append(measure(out)["steps"])  # type: ignore[arg-type]
                    out.unlink()
            same = ns["alone"] == ns["coordinator"] == ns["auction"]
            mean = {k: statistics.fmean(v) for k, v in ns.items()}
            print(
                f"{team:>9} {mean['alone']:>9.1f} {mean['coordinator']:>12.1f} "
                f"{mean['auction']:>9.1f} {'yes' if same else 'NO':>7}",
                flush=True,
            )
            figures["exploration"][str(team)] = ns  # type: ignore[index]
    if args.json:
        write_json(args.json, json.loads(json.dumps(figures)))
    return 0
