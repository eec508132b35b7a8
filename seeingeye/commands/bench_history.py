"""`seeingeye bench history`: what the publishers' history costs, and what it saves of a record
(docs/faults.md, "A recorder that stalls or dies").

Without it (`history = 0`) and with it (the default, 15 s), alternating, the demo's navlab
mission (physics, speed 30) recorded: the coordinator's step latency, the mission's wall time,
and the most memory the world and the coordinator held (VmHWM). Then the recording's
completeness, counted against the senders' own counts (each process says at its end what it
sent, key by key; log lines aside): an undisturbed mission, one whose recorder is frozen for
12 s from step 5 (SIGSTOP, SIGCONT), one whose recorder is SIGKILLed at step 5 and started
again by the launcher, at speed 10 as in issue 35's measurement, each with and without history.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader

from base.errors import InputError
from base.files import write_json
from base.launchfile import with_settings
from seeingeye.broken import BROKEN
from seeingeye.paths import LAUNCH, ROOT

FREEZE = 12.0  # seconds the recorder is stopped
AT_STEP = 5


def sent_counts(text: str) -> Counter[str]:
    """The senders' own counts (`Bus.close`'s line), key by key, log lines aside."""
    sent: Counter[str] = Counter()
    for m in re.finditer(r"sent \d+ messages on \d+ keys \((.*)\)", text):
        for item in m.group(1).split(", "):
            key, n = item.rsplit(" ", 1)
            if not key.startswith("log/"):
                sent[key] += int(n)
    return sent


def recorded_counts(parts: list[Path]) -> Counter[str]:
    """The raw messages of every part, key by key (relative), read linearly (a part may be cut)."""
    got: Counter[str] = Counter()
    for part in parts:
        keys: dict[int, str] = {}
        try:
            with part.open("rb") as f:
                for record in StreamReader(f, skip_magic=False).records:
                    if isinstance(record, Channel) and record.topic.startswith("raw/"):
                        keys[record.id] = record.topic[4:]
                    elif isinstance(record, Message) and record.channel_id in keys:
                        got[keys[record.channel_id]] += 1
        except BROKEN:
            pass
    return got


@dataclass
class Record:
    """One recorded mission and how whole its record is."""

    wall_s: float
    sent: int
    recorded: int  # of the messages sent, those in the file (each at most as often as sent)
    extra: int  # copies beyond what was sent
    lost_in_gaps: int
    latency_ms: list[float] = field(default_factory=list)
    rss_mb: dict[str, float] = field(default_factory=dict)
    text: str = ""

    @property
    def share(self) -> float:
        return self.recorded / self.sent if self.sent else 0.0


def _rss(pid: int) -> float | None:
    """The most memory a process held so far (VmHWM), MB."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def mission(
    folder: Path, launch: Path, speed: float, blow: str = "", history: float | None = None
) -> Record:
    """`launch` recorded at `speed`; `blow`: "freeze" or "kill" the recorder at step AT_STEP."""
    path = launch
    if history is not None:
        path = folder / f"{launch.stem}-h{history:g}.toml"
        path.write_text(with_settings(launch, history=history))
    out = folder / f"run-{blow or 'calm'}-{history}.mcap"
    for old in folder.glob(f"{out.stem}*.mcap"):
        old.unlink()
    run = out.with_suffix(".json")
    argv = [sys.executable, "-m", "seeingeye", "launch", str(path), "--speed", f"{speed:g}"]
    proc = subprocess.Popen(
        [*argv, "--record", str(out), "--json", str(run)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    started = time.monotonic()
    lines: list[str] = []
    pids: dict[str, int] = {}
    rss: dict[str, float] = {}
    assert proc.stdout is not None
    stdout = proc.stdout
    for line in stdout:
        lines.append(line)
        if m := re.match(r"started (\S+) pid (\d+)", line):
            pids[m.group(1)] = int(m.group(2))
        if line.startswith("step 0:"):
            break
    reader = threading.Thread(target=lambda: lines.extend(stdout), daemon=True)
    reader.start()
    if blow:
        time.sleep(AT_STEP * 6.0 / speed)
        recorder = pids["recorder"]
        if blow == "freeze":
            os.kill(recorder, signal.SIGSTOP)
            time.sleep(FREEZE)
            os.kill(recorder, signal.SIGCONT)
        else:
            os.kill(recorder, signal.SIGKILL)
    while proc.poll() is None:
        for name in ("world", "coordinator"):
            if name in pids and (seen := _rss(pids[name])) is not None:
                rss[name] = max(rss.get(name, 0.0), seen)
        time.sleep(0.1)
    reader.join(timeout=10)
    wall = time.monotonic() - started
    text = "".join(lines)
    if proc.returncode != 0:
        raise InputError(f"the mission failed: {text[-800:]}")
    from seeingeye.commands.record import recording_parts

    sent = sent_counts(text)
    got = recorded_counts(recording_parts(out))
    lost = sum(int(n) for n in re.findall(r"(\d+) lost in \d+ gaps", text))
    latency = json.loads(run.read_text()).get("coordinator_latency_ms", [])
    return Record(
        wall_s=wall,
        sent=sum(sent.values()),
        recorded=sum(min(got[k], n) for k, n in sent.items()),
        extra=sum(max(0, got[k] - n) for k, n in sent.items()),
        lost_in_gaps=lost,
        latency_ms=latency,
        rss_mb=rss,
        text=text,
    )


def _p(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))] if ordered else 0.0


def bench_history(args: argparse.Namespace) -> int:
    runs = args.trials or 3
    navlab = LAUNCH / "navlab.toml"
    cost: dict[str, list[Record]] = {"without": [], "with": []}
    rows: dict[str, Record] = {}
    with tempfile.TemporaryDirectory(prefix="bench-history-") as tmp:
        folder = Path(tmp)
        for n in range(2 * runs):
            which = "with" if n % 2 else "without"
            cost[which].append(mission(folder, navlab, 30.0, history=15.0 if n % 2 else 0.0))
            print(f"run {n + 1}/{2 * runs} ({which} history): {cost[which][-1].wall_s:.1f} s")
        for blow in ("", "freeze", "kill"):
            for history in (0.0, 15.0):
                rows[f"{blow or 'calm'} {history:g}"] = got = mission(
                    folder, navlab, 10.0, blow, history
                )
                print(f"{blow or 'undisturbed'}, history {history:g} s: {got.share:.2%} recorded")
    print()
    print(f"navlab, physics, speed 30, recorded; {runs} runs each, alternating")
    print(f"{'':<40}{'without history':>18}{'with history (15 s)':>22}")

    def pooled(which: str, q: float) -> str:
        return f"{_p([v for r in cost[which] for v in r.latency_ms], q):.1f}"

    def med(which: str, get) -> str:  # type: ignore[no-untyped-def]
        return f"{statistics.median(get(r) for r in cost[which]):.1f}"

    for name, a, b in (
        ("coordinator latency p50 (ms)", pooled("without", 0.5), pooled("with", 0.5)),
        ("coordinator latency p99 (ms)", pooled("without", 0.99), pooled("with", 0.99)),
        ("mission wall time, median (s)", med("without", lambda r: r.wall_s),
         med("with", lambda r: r.wall_s)),
        ("world's memory, most (MB)", med("without", lambda r: r.rss_mb.get("world", 0)),
         med("with", lambda r: r.rss_mb.get("world", 0))),
        ("coordinator's memory, most (MB)",
         med("without", lambda r: r.rss_mb.get("coordinator", 0)),
         med("with", lambda r: r.rss_mb.get("coordinator", 0))),
    ):  # fmt: skip
        print(f"{name:<40}{a:>18}{b:>22}")
    print()
    print(
        "the record's completeness at speed 10 (against the senders' own counts), target ≥ 99.9 %"
    )
    print(f"{'':<40}{'without history':>18}{'with history (15 s)':>22}")
    for blow, label in (("calm", "undisturbed"), ("freeze", f"recorder frozen {FREEZE:g} s"),
                        ("kill", "recorder SIGKILLed, restarted")):  # fmt: skip
        a, b = rows[f"{blow} 0"], rows[f"{blow} 15"]
        print(f"{label:<40}{a.share:>18.2%}{b.share:>22.2%}")
        print(f"{'  its wall time (s)':<40}{a.wall_s:>18.1f}{b.wall_s:>22.1f}")
    if args.json:
        keep = {k: {**asdict(r), "text": ""} for k, r in rows.items()}
        write_json(
            args.json,
            {"cost": {k: [{**asdict(r), "text": ""} for r in v] for k, v in cost.items()},
             "completeness": keep},
        )  # fmt: skip
    return 0
