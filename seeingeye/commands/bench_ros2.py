"""`seeingeye bench ros2`: what speaking ROS 2 costs (docs/ros2.md).

The demo's navlab mission (physics, CP and OA), recorded, `--runs` times without the live
bridge and as often with it (alternating, so a busy spell of the machine falls on both), the
bridge meeting a Zenoh router that stands in for rmw_zenoh's (`seeingeye router`; ROS 2
itself cannot be installed here). Side by side: the coordinator's step latency (from its
last report of a step to its next commands, the run's JSON), the mission's wall time, the
bridge's CPU (from /proc, while it runs) as a share of one core; then each recording exported
(`record export --ros2`): the time it took and the bag's size, per minute of mission.
"""

from __future__ import annotations

import argparse
import json
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from base.errors import InputError
from base.files import write_json
from seeingeye.commands.bench_recording import _cpu_seconds
from seeingeye.paths import LAUNCH, ROOT


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _p(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))] if ordered else 0.0


def _mission(folder: Path, n: int, ros2: str | None) -> dict[str, object]:
    out, run = folder / f"run{n}.mcap", folder / f"run{n}.json"
    argv = [sys.executable, "-m", "seeingeye", "launch", str(LAUNCH / "navlab.toml")]
    argv += ["--record", str(out), "--json", str(run)] + (["--ros2", ros2] if ros2 else [])
    started = time.monotonic()
    proc = subprocess.Popen(
        argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    lines: list[str] = []
    assert proc.stdout is not None
    stdout = proc.stdout
    reader = threading.Thread(target=lambda: lines.extend(stdout), daemon=True)
    reader.start()
    pid, cpu = None, 0.0
    while proc.poll() is None:  # the bridge's CPU time, until it is gone
        if ros2 and pid is None and (m := re.search(r"started bridge pid (\d+)", "".join(lines))):
            pid = int(m.group(1))
        if pid is not None and (seen := _cpu_seconds(pid)) is not None:
            cpu = seen
        time.sleep(0.05)
    reader.join(timeout=10)
    wall = time.monotonic() - started
    text = "".join(lines)
    if proc.returncode != 0:
        raise InputError(f"the mission failed: {text[-800:]}")
    latency = json.loads(run.read_text()).get("coordinator_latency_ms", [])
    bridged = re.search(r"bridged (\d+) messages as (\d+) ROS 2 messages", text)
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "seeingeye", "record", "export", str(out), "--ros2",
         str(folder / f"bag{n}")],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    export_s = time.perf_counter() - t0
    if done.returncode != 0:
        raise InputError(f"the export failed: {done.stderr[-500:]}")
    span = re.search(r"\(([\d.]+) s of mission\)", done.stdout)
    minutes = float(span.group(1)) / 60 if span else 0.0
    bag = sum(p.stat().st_size for p in (folder / f"bag{n}").glob("*.mcap"))
    return {
        "bridge": bool(ros2),
        "wall_s": wall,
        "latency_ms": latency,
        "bridge_cpu_s": cpu,
        "ros2_messages": int(bridged.group(2)) if bridged else 0,
        "mission_min": minutes,
        "export_s": export_s,
        "bag_bytes": bag,
    }


def bench_ros2(args: argparse.Namespace) -> int:
    runs = args.trials or 3
    port = _free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    router = subprocess.Popen(
        [sys.executable, "-m", "seeingeye", "router", "--listen", endpoint],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    results: list[dict[str, object]] = []
    try:
        with tempfile.TemporaryDirectory(prefix="bench-ros2-") as tmp:
            for n in range(2 * runs):
                on = n % 2 == 1
                result = _mission(Path(tmp), n, endpoint if on else None)
                results.append(result)
                print(
                    f"run {n + 1}/{2 * runs} ({'with' if on else 'without'} the bridge): "
                    f"{result['wall_s']:.1f} s",
                    flush=True,
                )
    finally:
        router.terminate()
        router.wait(timeout=10)
    off = [r for r in results if not r["bridge"]]
    on = [r for r in results if r["bridge"]]

    def pooled(group: list[dict[str, object]], q: float) -> float:
        return _p([v for r in group for v in r["latency_ms"]], q)  # type: ignore[attr-defined]

    def median(group: list[dict[str, object]], key: str) -> float:
        return statistics.median(float(r[key]) for r in group)  # type: ignore[arg-type]

    share = statistics.median(float(r["bridge_cpu_s"]) / float(r["wall_s"]) for r in on)  # type: ignore[arg-type]
    print()
    print(f"navlab, physics, speed 30, recorded; {runs} runs each, alternating")
    print(f"{'':<40}{'without the bridge':>20}{'with the bridge':>20}")
    rows = [
        ("coordinator latency p50 (ms)", f"{pooled(off, 0.5):.1f}", f"{pooled(on, 0.5):.1f}"),
        ("coordinator latency p99 (ms)", f"{pooled(off, 0.99):.1f}", f"{pooled(on, 0.99):.1f}"),
        ("mission wall time, median (s)", f"{median(off, 'wall_s'):.1f}",
         f"{median(on, 'wall_s'):.1f}"),
        ("bridge CPU, share of a core", "–", f"{share:.1%}"),
        ("ROS 2 messages published, median", "–", f"{median(on, 'ros2_messages'):.0f}"),
    ]  # fmt: skip
    for name, a, b in rows:
        print(f"{name:<40}{a:>20}{b:>20}")
    minutes = [float(r["mission_min"]) for r in results]  # type: ignore[arg-type]
    per_min_s = statistics.median(
        float(r["export_s"]) / m for r, m in zip(results, minutes, strict=True) if m
    )  # type: ignore[arg-type]
    per_min_mb = statistics.median(
        float(r["bag_bytes"]) / 1e6 / m for r, m in zip(results, minutes, strict=True) if m
    )  # type: ignore[arg-type]
    print()
    print(
        f"record export --ros2 ({len(results)} recordings, median): {per_min_s:.1f} s and "
        f"{per_min_mb:.1f} MB per minute of mission"
    )
    if args.json:
        write_json(args.json, {"runs": results, "export_s_per_min": per_min_s,
                               "bag_mb_per_min": per_min_mb})  # fmt: skip
    return 0
