"""`seeingeye bench tls`: what TLS and the access rules cost, beside plain TCP, in one run.

Two figures for each transport — plain TCP, TLS with mutual authentication, TLS plus the
access rules — and each meeting — peers at the world's listener, or at a router:

- a report → command round trip between two processes (an "agent" publishes its report, a
  "coordinator" answers with a command; the pair the mission's step waits on), N times;
- the navlab mission through `seeingeye launch` (grid motion at speed 300): the coordinator's
  step latency (last report in → commands out) and the launch's wall time, handshakes and
  certificates included.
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
from base.launchfile import relocated
from base.messages import Command, Report
from base.security import Security, make_certs
from seeingeye.commands.bench_auction import _percentile
from seeingeye.paths import ROOT

TEAM = ["coordinator", "obs1"]
TRANSPORTS = ("tcp", "tls", "tls+acl")


def _security(folder: Path, transport: str, me: str) -> Security | None:
    if transport == "tcp":
        return None
    return Security(folder, me, TEAM, acl=transport == "tls+acl")


def echo(namespace: str, endpoint: str, certs: str, transport: str) -> None:
    """The child: answer every report of obs1 with a command of the same step, until stdin
    closes."""
    security = _security(Path(certs), transport, "coordinator")
    with Bus(namespace, connect=[endpoint], security=security) as bus:

        def answer(_key: str, report: Report) -> None:
            bus.publish("robot/obs1/cmd", Command("obs1", report.step, report.cell, None))

        bus.subscribe("robot/obs1/report", Report, answer)
        print("ready", flush=True)
        sys.stdin.read()


def round_trips(folder: Path, transport: str, count: int) -> list[float]:
    """`count` report → command round trips in milliseconds, after a warm-up."""
    namespace = f"bench-tls-{uuid.uuid4().hex[:8]}"
    got: dict[int, float] = {}
    arrived = threading.Condition()

    def on_command(_key: str, command: Command) -> None:
        with arrived:
            got.setdefault(command.step, time.perf_counter())
            arrived.notify_all()

    with Bus(namespace, security=_security(folder, transport, "obs1")) as bus:
        bus.subscribe("robot/obs1/cmd", Command, on_command)
        child = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "seeingeye.commands.bench_tls",
                namespace,
                bus.endpoints()[0],
                str(folder),
                transport,
            ],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        try:
            assert child.stdout is not None and child.stdout.readline().strip() == "ready"
            times: list[float] = []
            step = 0
            while len(times) < count + 50:  # the first 50 warm the link up
                step += 1
                sent = time.perf_counter()
                bus.publish("robot/obs1/report", Report("obs1", step, (0, 0), True, []))
                with arrived:
                    if arrived.wait_for(lambda s=step: s in got, timeout=1.0):
                        times.append(1e3 * (got[step] - sent))
            return times[50:]
        finally:
            if child.stdin is not None:
                child.stdin.close()
            child.wait(10)


def mission(folder: Path, transport: str, router: bool) -> dict[str, float]:
    text = relocated(ROOT / "launch" / "navlab-paper.toml")
    if transport != "tcp":
        text += f"\n[security]\nacl = {'true' if transport == 'tls+acl' else 'false'}\n"
    if router:
        text += "\n[router]\n"
    launch_file = folder / f"mission-{transport}-{router}.toml"
    launch_file.write_text(text)
    out = folder / "run.json"
    start = time.perf_counter()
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
            "--json",
            str(out),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"the {transport} mission failed:\n{done.stdout[-1500:]}")
    run = json.loads(out.read_text())
    latency = run["coordinator_latency_ms"]
    return {
        "steps": run["N"],
        "median_ms": statistics.median(latency),
        "p99_ms": _percentile(latency, 0.99),
        "wall_s": wall,
    }


def bench_tls(args: argparse.Namespace) -> int:
    count = 300 if args.quick else 2000
    repeats = 1 if args.quick else 3
    figures: dict[str, dict] = {"round_trip": {}, "mission": {}}
    with tempfile.TemporaryDirectory(prefix="bench-tls-") as tmp:
        folder = Path(tmp)
        make_certs(folder, TEAM, days=1)
        print(f"report → command round trip between two processes, {count} times:")
        print(f"{'transport':>9} {'median ms':>10} {'p99 ms':>8}")
        for transport in TRANSPORTS:
            times = round_trips(folder, transport, count)
            row = {"median_ms": statistics.median(times), "p99_ms": _percentile(times, 0.99)}
            figures["round_trip"][transport] = row
            print(f"{transport:>9} {row['median_ms']:>10.3f} {row['p99_ms']:>8.3f}", flush=True)
        print(f"\nthe navlab mission, grid motion at speed 300, best of {repeats}:")
        print(
            f"{'transport':>9} {'meeting':>8} {'steps':>6} {'step median ms':>15} "
            f"{'p99 ms':>8} {'launch s':>9}"
        )
        for router in (False, True):
            for transport in TRANSPORTS:
                runs = [mission(folder, transport, router) for _ in range(repeats)]
                row = min(runs, key=lambda r: r["median_ms"])
                meeting = "router" if router else "peers"
                figures["mission"][f"{transport} {meeting}"] = runs
                print(
                    f"{transport:>9} {meeting:>8} {row['steps']:>6} {row['median_ms']:>15.2f} "
                    f"{row['p99_ms']:>8.2f} {row['wall_s']:>9.2f}",
                    flush=True,
                )
    if args.json:
        write_json(args.json, figures)
    return 0


if __name__ == "__main__":
    echo(*sys.argv[1:5])
