"""A noisy member is named (issue 35, item 4): a process holding obs2's own certificate floods
obs2's report key with garbage and 4 MiB payloads mid-mission, over TLS and the access rules
(so only obs2's keys are open to it). The mission reaches the goal, loses no good report, and
the launcher names obs2, once."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import threading
import time

from conftest import LAUNCH, ROOT

from base.bus import Bus
from base.launchfile import with_settings
from base.security import Security, team_names

FLOOD_SECONDS = 3.0


def flood(namespace: str, endpoint: str, certs, stop: threading.Event, sent: list[int]) -> None:
    team = team_names(["obs1", "obs2", "obs3", "actor"], recorder=False, routers=1)
    with Bus(
        namespace, connect=endpoint.split(","), security=Security(certs, "obs2", team), client=True
    ) as bus:
        key = bus.key("robot/obs2/report")
        big = os.urandom(4 << 20)
        for _ in range(20):
            bus.session.put(key, big)
            sent[0] += 1
        end = time.monotonic() + FLOOD_SECONDS
        while time.monotonic() < end and not stop.is_set():
            bus.session.put(key, os.urandom(sent[0] % 60))
            sent[0] += 1


def test_a_member_that_floods_is_named_and_the_mission_goes_on(tmp_path):
    certs = tmp_path / "certs"
    certs.mkdir()
    path = tmp_path / "secure.toml"
    path.write_text(
        with_settings(LAUNCH / "navlab-secure.toml", world="grid", speed=30.0).replace(
            "[security]\ntls = true\n", f'[security]\ntls = true\ncerts = "{certs}"\n'
        )
    )
    made = subprocess.run(
        [sys.executable, "-m", "seeingeye", "certs", str(certs), "--launch", str(path)],
        capture_output=True, text=True, cwd=ROOT, timeout=60,
    )  # fmt: skip
    assert made.returncode == 0, made.stderr
    proc = subprocess.Popen(
        [sys.executable, "-m", "seeingeye", "launch", str(path)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT,
    )  # fmt: skip
    stop = threading.Event()
    sent = [0]
    lines: list[str] = []
    try:
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("step 0:"):
                break
        namespace, endpoint = re.search(r"namespace (\S+) endpoint (\S+)", "".join(lines)).groups()
        endpoint = endpoint.replace("tls/", "tcp/")  # Bus makes them TLS again
        flooder = threading.Thread(
            target=flood, args=(namespace, endpoint, certs, stop, sent), daemon=True
        )
        flooder.start()
        rest = proc.communicate(timeout=240)[0]
    finally:
        stop.set()
        proc.kill()
    text = "".join(lines) + rest
    assert proc.returncode == 0 and "mission reached" in text, text[-3000:]
    assert sent[0] > 1000
    assert "robots lost: none" in text
    assert not re.search(r"obs2 missed \d+ reports", text), text[-3000:]
    named = re.findall(r"^launch: (\S+) floods the bus: .*$", text, re.M)
    assert named == ["obs2"], text[-3000:]
