"""`seeingeye bench recording [--against REV]`: what recording a mission costs, and what
drawing one takes.

Runs the paper's navlab mission (`launch/navlab-paper.toml`, physics, ×30) with `--record`,
watching the recorder's CPU time in /proc while it runs, then reports: the mission's wall time,
the file's size per mission minute, the recorder's CPU share of one core, the bytes by kind of
channel (raw msgpack, JSON, views) before compression, and `record plot` / `record video`
times on the file. With `--against REV` the same mission also runs from a git worktree of REV,
in the same run, and the table shows both side by side (the figures before and after a change).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

from mcap.reader import make_reader

from base.errors import InputError
from base.files import write_json
from seeingeye.paths import ROOT

TICK = os.sysconf("SC_CLK_TCK")


def _cpu_seconds(pid: int) -> float | None:
    """User + system CPU seconds of a live process, from /proc; None once it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / TICK


def _mission(checkout: Path, out: Path) -> dict[str, float]:
    """One recorded navlab mission launched from `checkout`; its wall time and the recorder's
    CPU seconds (the last reading before it exited)."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    paper = checkout / "launch" / "navlab-paper.toml"
    if not paper.exists():  # a revision from before it was named so: the paper's was navlab.toml
        paper = checkout / "launch" / "navlab.toml"
    launch = [sys.executable, "-m", "seeingeye", "launch", str(paper)]
    started = time.monotonic()
    proc = subprocess.Popen(
        [*launch, "--record", str(out)],
        cwd=checkout,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    lines: list[str] = []
    assert proc.stdout is not None
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    pid, cpu = None, 0.0
    while proc.poll() is None:  # sample the recorder's CPU time until it is gone
        if pid is None and (m := re.search(r"started recorder pid (\d+)", "".join(lines))):
            pid = int(m.group(1))
        if pid is not None and (seen := _cpu_seconds(pid)) is not None:
            cpu = seen
        time.sleep(0.05)
    reader.join(timeout=10)
    wall = time.monotonic() - started
    text = "".join(lines)
    if proc.returncode != 0 or pid is None:
        raise InputError(f"the mission from {checkout} failed: {text[-500:]}")
    steps = re.search(r"mission \S+: (\d+) steps", text)
    return {"wall_s": wall, "recorder_cpu_s": cpu, "steps": int(steps.group(1)) if steps else 0}


def _bytes_by_kind(path: Path) -> Counter[str]:
    kinds: Counter[str] = Counter()
    with path.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            if channel.message_encoding == "msgpack":
                kind = "raw msgpack"
            elif channel.topic.startswith("/views") or channel.topic == "/tf":
                kind = f"views ({channel.message_encoding})"
            else:
                kind = "JSON messages"
            kinds[kind] += len(message.data)
    return kinds


def _timed(*args: str) -> float:
    started = time.monotonic()
    done = subprocess.run(
        [sys.executable, "-m", "seeingeye", *args], capture_output=True, text=True, cwd=ROOT
    )
    if done.returncode != 0:
        raise InputError(f"seeingeye {' '.join(args)} failed: {done.stderr.strip()}")
    return time.monotonic() - started


def _figures(checkout: Path, folder: Path, name: str, draw: bool) -> dict[str, object]:
    out = folder / f"{name}.mcap"
    run = _mission(checkout, out)
    size = out.stat().st_size
    minutes = run["wall_s"] / 60
    figures: dict[str, object] = {
        **run,
        "file_bytes": size,
        "mb_per_mission_minute": size / 1e6 / minutes,
        "recorder_cpu_share": run["recorder_cpu_s"] / run["wall_s"],
        "bytes_by_kind": dict(_bytes_by_kind(out)),
    }
    if draw:
        figures["plot_s"] = _timed("record", "plot", str(out), "--out", str(folder / "p.png"))
        figures["video_s"] = _timed("record", "video", str(out), "--out", str(folder / "v.mp4"))
    return figures


def _worktree(rev: str, folder: Path) -> Path:
    tree = folder / "against"
    done = subprocess.run(
        ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), rev],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        raise InputError(f"--against {rev}: {done.stderr.strip() or 'no such revision'}")
    return tree


def bench_recording(args: argparse.Namespace) -> int:
    with tempfile.TemporaryDirectory(prefix="seeingeye-bench-") as tmp:
        folder = Path(tmp)
        runs: dict[str, dict[str, object]] = {}
        tree = _worktree(args.against, folder) if args.against else None
        try:
            print("recording the navlab mission (physics, ×30) …", flush=True)
            runs["this tree"] = _figures(ROOT, folder, "now", draw=True)
            if tree is not None:
                print(f"… and again from {args.against}", flush=True)
                runs[args.against] = _figures(tree, folder, "before", draw=False)
        finally:
            if tree is not None:
                subprocess.run(
                    ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)],
                    capture_output=True,
                )
    names = list(runs)
    rows = [
        ("mission steps", "steps", "{:.0f}"),
        ("mission wall time (s)", "wall_s", "{:.1f}"),
        ("file (MB)", "file_bytes", "{:.2f}", 1e-6),
        ("MB per mission minute", "mb_per_mission_minute", "{:.2f}"),
        ("recorder CPU (s)", "recorder_cpu_s", "{:.2f}"),
        ("recorder CPU share of a core", "recorder_cpu_share", "{:.1%}"),
        ("record plot (s)", "plot_s", "{:.2f}"),
        ("record video (s)", "video_s", "{:.2f}"),
    ]
    print(f"\n{'':32s}" + "".join(f"{n:>16s}" for n in names))
    for label, key, form, *scale in rows:
        cells = []
        for n in names:
            value = runs[n].get(key)
            cells.append(
                "—" if value is None else form.format(float(value) * (scale[0] if scale else 1))
            )
        print(f"{label:32s}" + "".join(f"{c:>16s}" for c in cells))
    kinds = sorted({k for r in runs.values() for k in r["bytes_by_kind"]})  # type: ignore[union-attr]
    for kind in kinds:
        cells = [
            f"{runs[n]['bytes_by_kind'].get(kind, 0) / 1e6:.2f}"  # type: ignore[union-attr]
            for n in names
        ]
        print(f"{'MB of ' + kind + ', uncompressed':32s}" + "".join(f"{c:>16s}" for c in cells))
    if args.json:
        write_json(args.json, runs)
    return 0
