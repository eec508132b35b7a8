"""`seeingeye bench mission`: the distributed system's figures, measured on this machine.

- the navlab mission's wall time through `seeingeye launch` (what `make demo` runs);
- coordinator latency: from the last report of a step arriving at the coordinator to the last
  command of the next step leaving it (fusion, planning, the map and mission messages);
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

from seeingeye.bus import Bus
from seeingeye.commands.output import write_json

ROOT = Path(__file__).resolve().parents[2]
CHILD = """
import sys, time
from seeingeye.bus import Bus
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
    with tempfile.TemporaryDirectory() as folder:
        record, out = Path(folder) / "navlab.mcap", Path(folder) / "run.json"
        t0 = time.perf_counter()
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "seeingeye",
                "launch",
                str(ROOT / "launch" / "navlab.toml"),
                "--record",
                str(record),
                "--json",
                str(out),
            ],
            capture_output=True,
            text=True,
            cwd=ROOT,
            timeout=600,
        )
        wall = time.perf_counter() - t0
        summary = [line for line in done.stdout.splitlines() if line.startswith("mission ")]
        print(
            f"navlab mission through the launcher: {wall:.1f} s wall "
            f"({summary[-1] if summary else 'no summary'})"
        )
        latency = json.loads(out.read_text())["coordinator_latency_ms"]
    print(
        f"coordinator latency, last report → next step's last command, {len(latency)} steps: "
        f"median {statistics.median(latency):.2f} ms, p99 {_percentile(latency, 0.99):.2f} ms "
        "(target p99 ≤ 5 ms)"
    )
    kills = liveliness(args.kills)
    print(
        f"liveliness after SIGKILL, {len(kills)} kills: median {statistics.median(kills):.1f} ms,"
        f" max {max(kills):.1f} ms (target ≤ 1 s)"
    )
    if args.json:
        write_json(args.json, {"wall_s": wall, "latency_ms": latency, "liveliness_ms": kills})
    return 0 if done.returncode == 0 else 1
