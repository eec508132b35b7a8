"""`seeingeye bench safety`: how soon, and how far from where it was struck, a robot nobody
drives is stopped (docs/faults.md, "A robot that dies or is trapped").

Each trial runs the navlab mission with physics under the paper's rules (every observer moves
every step), SIGKILLs obs2's agent in the middle of a brisk drive, then SIGSTOPs obs3's
(hung, its port still open), and reads both robots' poses from the world over the bus, with a
subscriber of its own: when each came to rest and how far it went
after the blow. Beside them, each robot's pace just before it: what every second without a
stop would have cost (29.6 cm in 3 s after the kill before the launcher stopped robots).
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import math
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from base.bus import Bus
from base.files import write_json
from base.launchfile import with_settings
from base.messages import Drive, Mission, Pose
from seeingeye.paths import LAUNCH, ROOT

#: the paper's rules: every observer moves every step (under CP one may stand on a viewpoint)
PAPER_RULES = {"algorithm": "C", "alpha": 30.0, "actor": "MA"}
SETTLE = 3.0  # wall seconds watched after the last blow
BEFORE = 0.5  # wall seconds before a blow over which its pace is taken
STILL = 2e-4  # metres: a robot within this of where it ends has stopped


@dataclass(frozen=True)
class Strike:
    """One robot after its agent was struck: wall seconds until its first pose at rest (within
    `STILL` of where it ended: an upper bound, a pose period late at worst), metres covered
    since, and its pace (m per wall second) just before."""

    stopped: float
    travel: float
    pace: float


@dataclass(frozen=True)
class Trial:
    out: str  # the launcher's output
    dead: Strike  # obs2, its agent SIGKILLed
    hung: Strike  # obs3, its agent SIGSTOPped


class Watch:
    """The mission seen from the bus: every robot's poses, its newest drive sample, the
    newest step."""

    def __init__(self) -> None:
        self.poses: dict[str, list[Pose]] = {}
        self.drive: dict[str, Drive] = {}
        self.step = -1
        self.lock = threading.Lock()

    def on_pose(self, _key: str, pose: Pose) -> None:
        with self.lock:
            self.poses.setdefault(pose.robot, []).append(pose)

    def on_drive(self, _key: str, drive: Drive) -> None:
        self.drive[drive.robot] = drive

    def on_mission(self, _key: str, mission: Mission) -> None:
        self.step = max(self.step, mission.step)

    def driving(self, robot: str, after_step: int, deadline: float) -> bool:
        """Wait until `robot` drives briskly, mid-step, in a step after `after_step`."""
        while time.monotonic() < deadline:
            d = self.drive.get(robot)
            mid_step = d is not None and d.step > after_step and 8 <= d.k <= 20
            if mid_step and abs(d.left) + abs(d.right) >= 300 and time.time() - d.stamp < 0.1:
                return True
            time.sleep(0.005)
        return False

    def strike(self, robot: str, at: float) -> Strike:
        """What `robot` did after a blow at wall time `at` (and just before it)."""
        with self.lock:
            track = [p for p in self.poses.get(robot, []) if p.stamp >= at - BEFORE]
        after = [p for p in track if p.stamp >= at]
        if len(after) < 2:
            raise RuntimeError(f"no poses of {robot} after the blow")
        end = after[-1]
        # the first pose from which on the robot stays put: a bound on when it stopped
        rest = len(after)
        while (
            rest > 0 and math.dist((after[rest - 1].x, after[rest - 1].y), (end.x, end.y)) <= STILL
        ):
            rest -= 1
        before = [p for p in track if p.stamp < at]
        return Strike(
            stopped=after[rest].stamp - at if rest < len(after) else after[-1].stamp - at,
            travel=_length(after),
            pace=_length(before) / BEFORE if before else 0.0,
        )


def _length(track: list[Pose]) -> float:
    return sum(math.dist((a.x, a.y), (b.x, b.y)) for a, b in itertools.pairwise(track))


def stop_trial(speed: float, folder: Path, max_steps: int = 14) -> Trial:
    """One mission: obs2's agent killed mid-drive after step 2, obs3's hung in a later step."""
    path = folder / "navlab-safety.toml"
    path.write_text(with_settings(LAUNCH / "navlab.toml", max_steps=max_steps, **PAPER_RULES))
    proc = subprocess.Popen(
        [sys.executable, "-m", "seeingeye", "launch", str(path), "--speed", f"{speed:g}"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT,
    )
    lines: list[str] = []
    pids: dict[str, int] = {}
    watch = Watch()
    try:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if m := re.match(r"started (\S+) pid (\d+)", line):
                pids[m.group(1)] = int(m.group(2))
            if "coordinator" in pids:
                break
        found = re.search(r"namespace (\S+) endpoint (\S+)", "".join(lines))
        if found is None or "coordinator" not in pids:
            raise RuntimeError("the launcher did not start:\n" + "".join(lines)[-2000:])
        namespace, endpoint = found.groups()
        stdout = proc.stdout
        reader = threading.Thread(target=lambda: lines.extend(stdout), daemon=True)
        reader.start()
        with Bus(namespace, connect=[endpoint]) as bus:
            bus.subscribe("robot/*/pose", Pose, watch.on_pose)
            bus.subscribe("robot/*/drive", Drive, watch.on_drive)
            bus.subscribe("mission", Mission, watch.on_mission)
            deadline = time.monotonic() + 90
            if not watch.driving("obs2", 2, deadline):
                raise RuntimeError("obs2 never drove:\n" + "".join(lines)[-2000:])
            killed = time.time()
            os.kill(pids["obs2"], signal.SIGKILL)
            if not watch.driving("obs3", watch.step + 1, deadline):
                raise RuntimeError("obs3 never drove:\n" + "".join(lines)[-2000:])
            hung = time.time()
            os.kill(pids["obs3"], signal.SIGSTOP)
            time.sleep(SETTLE)
            dead, frozen = watch.strike("obs2", killed), watch.strike("obs3", hung)
            os.kill(pids["obs3"], signal.SIGKILL)
        proc.wait(timeout=60 + max_steps * 6.0 / speed * 4)
        reader.join(timeout=5)
    finally:
        proc.kill()
        for pid in pids.values():  # the mission's own, whatever became of the launcher
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
    return Trial("".join(lines), dead, frozen)


def bench_safety(args: argparse.Namespace) -> int:
    speed = args.speed or 5.0
    trials = args.trials or 3
    runs: list[Trial] = []
    with tempfile.TemporaryDirectory(prefix="bench-safety-") as tmp:
        for n in range(trials):
            trial = stop_trial(speed, Path(tmp))
            runs.append(trial)
            d, h = trial.dead, trial.hung
            print(
                f"trial {n + 1}: killed {1e3 * d.stopped:.0f} ms {100 * d.travel:.2f} cm, "
                f"hung {1e3 * h.stopped:.0f} ms {100 * h.travel:.2f} cm",
                flush=True,
            )
    print()
    print(f"navlab, physics, speed {speed:g}, {trials} trials: median / worst")
    print(f"{'':<38}{'killed agent (obs2)':>22}{'hung agent (obs3)':>22}{'target':>12}")
    rows = [
        ("stopped after (ms)", lambda s: 1e3 * s.stopped, "%.0f", "≤ 300"),
        ("travel after the blow (cm)", lambda s: 100 * s.travel, "%.2f", "≤ 2"),
        ("unstopped, a second at its pace (cm)", lambda s: 100 * s.pace, "%.1f", ""),
    ]
    for name, value, fmt, target in rows:
        cells = []
        for which in ("dead", "hung"):
            values = [value(getattr(t, which)) for t in runs]
            cells.append(f"{fmt % statistics.median(values)} / {fmt % max(values)}")
        print(f"{name:<38}{cells[0]:>22}{cells[1]:>22}{target:>12}")
    print("(targets: the killed agent's robot; a hung agent's is said after 0.5 s of silence)")
    if args.json:
        write_json(
            args.json,
            {
                "speed": speed,
                "trials": [{"killed": asdict(t.dead), "hung": asdict(t.hung)} for t in runs],
            },
        )
    return 0
