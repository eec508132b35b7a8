"""The recorder's disk fills (issue 35, item 3): the mission goes on, the launcher says in one
line that recording stopped, and the file holds what came before, readable by `record info`
(or `record recover`, where it is torn)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
import time

import pytest
from conftest import LAUNCH, ROOT

root_only = pytest.mark.skipif(os.geteuid() != 0, reason="mounting a tmpfs needs root")


def info(path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "seeingeye", "record", "info", str(path)],
        capture_output=True, text=True, cwd=ROOT, timeout=60,
    )  # fmt: skip


@root_only
def test_a_disk_filled_mid_mission_stops_the_record_not_the_mission(tmp_path):
    """An 8 MB tmpfs for the recording, filled to the last byte by another process at the
    mission's start: the recorder's next write fails, it frees the space it held in reserve
    and finishes the file whole; the mission reaches the goal."""
    disk = tmp_path / "disk"
    disk.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", str(disk)], check=True)
    try:
        out = disk / "run.mcap"
        proc = subprocess.Popen(
            [sys.executable, "-m", "seeingeye", "launch", str(LAUNCH / "navlab.toml"),
             "--world", "grid", "--speed", "30", "--record", str(out)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT,
        )  # fmt: skip
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("step 0:"):
                break
        time.sleep(1.0)
        free = os.statvfs(disk)
        with (disk / "filler").open("wb") as filler:  # someone else's file takes the rest
            os.posix_fallocate(filler.fileno(), 0, free.f_bavail * free.f_frsize)
        rest = proc.communicate(timeout=180)[0]
        text = "".join(lines) + rest
        assert proc.returncode == 0 and "mission reached" in text, text[-3000:]
        said = re.findall(r"^launch: recording stopped: .*$", text, re.M)
        assert said == [
            f"launch: recording stopped: the recorder's disk is full; {out} holds what came "
            "before (the mission goes on)"
        ]
        held = re.search(r"recording stopped: (.*); \S+ holds the (\d+) messages", text)
        assert (
            held and held.group(1) in ("No space left on device",)
        ) or "nearly full" in held.group(1)
        listed = info(out)
        assert listed.returncode == 0, listed.stderr
        count = re.search(r"(\d+) channels, (\d+) messages", listed.stdout)
        assert "no summary" not in listed.stdout  # finished whole: indexed, with its summary
        assert count and int(count.group(2)) == int(held.group(2)) > 100
        assert "restart: the recorder" not in text  # a new part could not be written either
        assert not (disk / "run.mcap.reserve").exists()
    finally:
        subprocess.run(["umount", str(disk)], check=False)


CAPPED = textwrap.dedent(
    """
    import resource, signal, sys, time
    from pathlib import Path
    from base.messages import Pose, encode
    from seeingeye.recorder import Recorder
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # beyond the cap, writes fail (EFBIG)
    resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))
    recorder = Recorder(Path(sys.argv[1]), "ns", {})
    sent = 0
    for n in range(40_000):
        if n % 2000 == 0:
            recorder.flush()
        if recorder.stopped:
            break
        payload = encode(Pose("obs1", n * 1e-4, 0.5, 0.0, 1.8e9 + n * 1e-3))
        recorder.on_sample("ns/robot/obs1/pose", payload, 1_800_000_000_000_000_000 + n * 10**6)
        sent += 1
    recorder.finish()
    print(sent, sum(recorder.counts.values()), recorder.stopped)
    """
)


def test_a_size_capped_file_stops_the_record_and_what_came_before_is_recovered(tmp_path):
    """No root: a file size cap (RLIMIT_FSIZE) in place of a full disk. The cap comes before
    the recorder can finish the file, so it is torn; `record recover` gives back every
    message written before the cap."""
    out = tmp_path / "capped.mcap"
    done = subprocess.run(
        [sys.executable, "-c", CAPPED, str(out)],
        capture_output=True, text=True, cwd=ROOT, timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    sent, counted, *why = done.stdout.split(maxsplit=2)
    assert "File too large" in why[0]
    assert int(sent) < 40_000 and int(counted) > 0  # it stopped, it did not crash
    listed = info(out)
    assert listed.returncode == 0 and "no summary: the file was cut" in listed.stdout
    fixed = subprocess.run(
        [sys.executable, "-m", "seeingeye", "record", "recover", str(out)],
        capture_output=True, text=True, cwd=ROOT, timeout=60,
    )  # fmt: skip
    assert fixed.returncode == 0, fixed.stderr
    back = info(out.with_name(out.name + ".recovered.mcap"))
    count = re.search(r"(\d+) messages", back.stdout)
    # what was flushed before the cap: at least all but the last flush's worth
    assert count and int(count.group(1)) >= 2000, back.stdout
