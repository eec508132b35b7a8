"""`seeingeye bench mission`: the distributed system's figures, measured on this machine.

- the navlab mission's wall time through `seeingeye launch` (what `make demo` runs);
- coordinator latency: from the last report of a step arriving at the coordinator to the last
  command of the next step leaving it (fusion, planning, the map and mission messages);
- pose fan-out: from the world stamping a pose to another process receiving it;
- liveliness: how long after a SIGKILL another process sees the robot gone.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path

from base.bus import Bus
from base.files import write_json
from base.messages import Pose
from seeingeye.paths import ROOT

CHILD = """
import sys, time
from base.bus import Bus
with Bus(sys.argv[1], connect=[sys.argv[2]]) as bus:
    bus.token("victim")
    print("ready", flush=True)
    time.sleep(60)
"""


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def liveliness(kills: int) -> list[float]:
    """Milliseconds from SIGKILL to the token's disappearance, over `kills` child processes."""
    times = []
    namespace = f"bench-{uuid.uuid4().hex[:8]}"
    with Bus(namespace) as bus:
        gone = threading.Event()
        here = threading.Event()

        def change(name: str, alive: bool) -> None:
            (here if alive else gone).set()

        bus.watch_alive(change)
        endpoint = bus.endpoints()[0]
        for _ in range(kills):
            here.clear()
            gone.clear()
            child = subprocess.Popen(
                [sys.executable, "-c", CHILD, namespace, endpoint],
                stdout=subprocess.PIPE,
                text=True,
            )
            assert child.stdout is not None
            child.stdout.readline()
            here.wait(10)
            t0 = time.perf_counter()
            child.kill()
            if gone.wait(10):
                times.append(1e3 * (time.perf_counter() - t0))
            child.wait()
    return times


def bench_mission(args: argparse.Namespace) -> int:
    fanout: list[float] = []
    with tempfile.TemporaryDirectory() as folder:
        record, out = Path(folder) / "navlab.mcap", Path(folder) / "run.json"
        argv = [
            sys.executable,
            "-m",
            "seeingeye",
            "launch",
            str(ROOT / "launch" / "navlab-paper.toml"),
            "--record",
            str(record),
            "--json",
            str(out),
        ]
        t0 = time.perf_counter()
        proc = subprocess.Popen(
            argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT
        )
        assert proc.stdout is not None
        lines = []
        for line in proc.stdout:  # the launcher names the run's namespace and endpoint first
            lines.append(line)
            if line.startswith("namespace "):
                break
        _, namespace, _, endpoint = lines[-1].split()

        def on_pose(_key: str, pose: Pose) -> None:
            fanout.append(1e3 * (time.time() - pose.stamp))

        with Bus(namespace, connect=[endpoint]) as bus:
            bus.subscribe("robot/obs1/pose", Pose, on_pose)  # one robot's: a light observer
            lines += proc.stdout.readlines()
            proc.wait(timeout=600)
        wall = time.perf_counter() - t0
        summary = [line for line in lines if line.startswith("mission ")]
        print(
            f"navlab mission through the launcher: {wall:.1f} s wall "
            f"({summary[-1].strip() if summary else 'no summary'})"
        )
        latency = json.loads(out.read_text())["coordinator_latency_ms"]
    print(
        f"coordinator latency, last report → next step's last command, {len(latency)} steps: "
        f"median {statistics.median(latency):.2f} ms, p99 {_percentile(latency, 0.99):.2f} ms "
        "(target p99 ≤ 5 ms)"
    )
    fanout = fanout[len(fanout) // 10 :]  # skip the start, while the mesh forms
    print(
        f"pose fan-out, world → another process, {len(fanout)} poses: median "
        f"{statistics.median(fanout):.2f} ms, p99 {_percentile(fanout, 0.99):.2f} ms "
        "(target p99 ≤ 2 ms)"
    )
    kills = liveliness(args.kills)
    print(
        f"liveliness after SIGKILL, {len(kills)} kills: median {statistics.median(kills):.1f} ms,"
        f" max {max(kills):.1f} ms (target ≤ 1 s)"
    )
    if args.json:
        write_json(
            args.json,
            {"wall_s": wall, "latency_ms": latency, "fanout_ms": fanout, "liveliness_ms": kills},
        )
    return 0 if proc.returncode == 0 else 1
