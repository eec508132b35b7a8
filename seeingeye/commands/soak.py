"""`seeingeye soak --missions N [--seed S]`: many missions, each with random faults, and a table.

Each mission is a shipped launch file (`navlab`, `navlab-1`, `navlab-6`, `navlab-auction`) run
through `seeingeye launch` with grid motion and recording, plus one to three faults drawn from
the seed: an observer SIGKILLed, an observer trapped, the coordinator SIGKILLed (the launcher
restarts it), the recorder SIGKILLed (restarted into a new part), garbage on every key for the
whole mission. A cut link needs network namespaces (`tests/test_hosts.py`) and is not drawn
here. The table: missions completed (the actor at the goal), steps, robots lost, messages
dropped by the processes, and how long a restarted coordinator took from its kill to resuming.
"""

from __future__ import annotations

import argparse
import os
import random
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from seeingeye.commands.output import write_json

ROOT = Path(__file__).resolve().parents[2]
MISSIONS = ("navlab.toml", "navlab-1.toml", "navlab-6.toml", "navlab-auction.toml")
FAULTS = ("kill observer", "trap observer", "kill coordinator", "kill recorder", "garbage")


@dataclass
class Result:
    mission: str
    faults: list[str]
    status: str = "none"
    steps: int = 0
    lost: list[str] = field(default_factory=list)
    dropped: int = 0  # keys on which some process dropped a message (logged once a key)
    recovery: list[float] = field(default_factory=list)  # seconds, coordinator kill → resume
    seconds: float = 0.0


def _faults(rnd: random.Random, mission: str, observers: list[str]) -> tuple[list[str], str]:
    """The faults of one mission, as names and as [[fault]] tables."""
    chosen = rnd.sample(FAULTS, rnd.randint(1, 3))
    if "auction" in mission:  # no coordinator to kill
        chosen = [f for f in chosen if f != "kill coordinator"] or ["kill observer"]
    if len(observers) == 1:  # the lone observer is the mission: keep it
        chosen = [f for f in chosen if "observer" not in f] or ["garbage"]
    victims = rnd.sample(observers, min(2, len(observers)))
    tables, names = [], []
    for fault in chosen:
        step = rnd.randint(5, 40)
        if fault == "kill observer":
            tables.append(f'[[fault]]\nat_step = {step}\nkill = "{victims[0]}"\n')
            names.append(f"kill {victims[0]} at {step}")
        elif fault == "trap observer":
            tables.append(f'[[fault]]\nat_step = {step}\ntrap = "{victims[-1]}"\n')
            names.append(f"trap {victims[-1]} at {step}")
        elif fault in ("kill coordinator", "kill recorder"):
            who = fault.split()[1]
            tables.append(f'[[fault]]\nat_step = {step}\nkill = "{who}"\n')
            names.append(f"kill {who} at {step}")
        else:
            names.append("garbage")
    return names, "\n".join(tables)


def _garbage(namespace: str, endpoint: str, stop: threading.Event) -> None:
    from seeingeye.bus import Bus

    keys = ["mission", "map", "robot/obs1/report", "robot/obs2/cmd", "robot/obs1/bids"]
    with Bus(namespace, connect=[endpoint]) as bus:
        n = 0
        while not stop.wait(0.01):
            for key in keys:
                bus.session.put(bus.key(key), os.urandom(n % 40))
                n += 1


def run_one(path: Path, mission: str, faults: list[str], folder: Path) -> Result:
    result = Result(mission, faults)
    started = time.monotonic()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "seeingeye",
            "launch",
            str(path),
            "--world",
            "grid",
            "--speed",
            "150",
            "--record",
            str(folder / "soak.mcap"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT,
    )
    stop = threading.Event()
    spewer = None
    kills: list[float] = []
    assert proc.stdout is not None
    try:
        for line in proc.stdout:
            m = re.match(r"namespace (\S+) endpoint (\S+)", line)
            if m and "garbage" in faults and spewer is None:
                spewer = threading.Thread(target=_garbage, args=(*m.groups(), stop))
                spewer.start()
            if re.match(r"fault: step \d+: SIGKILL coordinator", line):
                kills.append(time.monotonic())
            if "resuming from the checkpoint" in line and kills:
                result.recovery.append(time.monotonic() - kills.pop(0))
            if "dropped a message on" in line:
                result.dropped += 1
            if m := re.match(r"mission (\S+): (\d+) steps, .*robots lost: (.*)$", line):
                result.status, result.steps = m.group(1), int(m.group(2))
                result.lost = [] if m.group(3) == "none" else m.group(3).split(", ")
        proc.wait(timeout=600)
    finally:
        stop.set()
        proc.kill()
        if spewer is not None:
            spewer.join(timeout=5)
    result.seconds = time.monotonic() - started
    return result


def soak(args: argparse.Namespace) -> int:
    from seeingeye.launchfile import load

    rnd = random.Random(args.seed)
    results: list[Result] = []
    with tempfile.TemporaryDirectory(prefix="soak-") as tmp:
        folder = Path(tmp)
        print(f"{'#':>3} {'mission':22} {'status':10} {'steps':>5} {'lost':14} faults")
        for n in range(1, args.missions + 1):
            mission = rnd.choice(MISSIONS)
            shipped = ROOT / "launch" / mission
            observers = [r.id for r in load(shipped).observers]
            names, tables = _faults(rnd, mission, observers)
            text = shipped.read_text().replace('"../maps/', f'"{ROOT}/maps/')
            path = folder / f"soak-{n}.toml"
            path.write_text(text + "\n" + tables)
            result = run_one(path, mission, names, folder)
            results.append(result)
            print(
                f"{n:>3} {mission:22} {result.status:10} {result.steps:>5} "
                f"{', '.join(result.lost) or '-':14} {'; '.join(names)}",
                flush=True,
            )
    done = [r for r in results if r.status == "reached"]
    recovery = [t for r in results for t in r.recovery]
    print(
        f"\n{len(done)} of {len(results)} missions completed (the actor at the goal); "
        f"steps median {statistics.median(r.steps for r in results):.0f}; "
        f"robots lost {sum(len(r.lost) for r in results)}; "
        f"keys with dropped messages {sum(r.dropped for r in results)}; "
        + (
            f"coordinator kill → resumed median {statistics.median(recovery):.2f} s, "
            f"worst {max(recovery):.2f} s ({len(recovery)} kills)"
            if recovery
            else "no coordinator killed"
        )
    )
    if args.json:
        write_json(args.json, {"missions": [r.__dict__ for r in results]})
    return 0 if len(done) == len(results) else 1
