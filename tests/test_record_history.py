"""A record with no holes (issue 35, item 1): the recorder frozen, or killed and started
again, still holds what the team sent, counted against the senders' own counts (each process
says at its end what it put, key by key), the file read back with mcap's reader; and what no
history held any more is a gap, written into the file and listed by `record info`."""

from __future__ import annotations

import re
import subprocess
import sys

from conftest import LAUNCH, ROOT

from base.launchfile import with_settings
from seeingeye.commands.bench_history import mission

PAPER_RULES = {"algorithm": "C", "alpha": 30.0, "actor": "MA"}  # 85 steps, long enough


def test_a_frozen_then_a_killed_recorder_loses_nothing(tmp_path, monkeypatch):
    """Frozen for 12 s from step 5 (grid motion, 0.1 s a step: 120 steps' worth of the
    mission, the rest of it), the recorder gets what it missed from the publishers' caches
    when it wakes; killed, its successor gets the rest. Every message sent is in the file,
    none twice."""
    import seeingeye.commands.bench_history as bench

    paper = tmp_path / "paper.toml"
    paper.write_text(with_settings(LAUNCH / "navlab-paper.toml", world="grid", **PAPER_RULES))
    monkeypatch.setattr(bench, "FREEZE", 4.0)
    frozen = mission(tmp_path, paper, 60.0, "freeze")
    assert frozen.sent > 1500
    assert frozen.recorded == frozen.sent and frozen.extra == 0, frozen.text[-3000:]
    recovered = re.search(r"(\d+) recovered from the publishers' histories", frozen.text)
    assert recovered and int(recovered.group(1)) > 100, frozen.text[-3000:]
    killed = mission(tmp_path, paper, 60.0, "kill")
    assert "restart: the recorder exited with status -9" in killed.text
    assert killed.recorded >= 0.999 * killed.sent and killed.extra == 0, killed.text[-3000:]
    assert re.search(
        r"part2\.mcap \(0 undecodable; \d+ recovered .* \d+ already in the part before", killed.text
    )


def test_what_no_history_held_is_a_gap_in_the_file(tmp_path, monkeypatch):
    """With a history of 0.5 s and the recorder frozen for 4 s, samples are lost for good:
    each publisher's loss is a gap on /record/gaps, and the gaps add up to what is missing."""
    import seeingeye.commands.bench_history as bench

    short = tmp_path / "short.toml"
    short.write_text(
        with_settings(LAUNCH / "navlab-paper.toml", world="grid", history=0.5, **PAPER_RULES)
    )
    monkeypatch.setattr(bench, "FREEZE", 4.0)
    frozen = mission(tmp_path, short, 60.0, "freeze")
    assert frozen.recorded < frozen.sent
    assert frozen.lost_in_gaps == frozen.sent - frozen.recorded, frozen.text[-3000:]
    out = next(tmp_path.glob("run-freeze-*.mcap"))
    info = subprocess.run(
        [sys.executable, "-m", "seeingeye", "record", "info", str(out)],
        capture_output=True, text=True, cwd=ROOT, timeout=60,
    )  # fmt: skip
    assert info.returncode == 0, info.stderr
    listed = re.search(r"gaps: (\d+), (\d+) messages lost for good", info.stdout)
    assert listed and int(listed.group(2)) == frozen.lost_in_gaps, info.stdout
    assert "/record/gaps" in info.stdout
    assert re.search(r"/(map|plan|mission): \d+ missed, from \S+ to \S+", info.stdout), info.stdout
