"""`seeingeye record play`: a recording back onto the bus, counted by an independent subscriber."""

import subprocess
import sys
import threading
import time
from collections import Counter

import pytest
from conftest import ROOT
from test_processes import cli

from base.bus import Bus
from seeingeye.commands.launch import free_port


def play(*args: str) -> subprocess.Popen:
    """`seeingeye record play` as a child whose output the test reads."""
    return subprocess.Popen(
        [sys.executable, "-m", "seeingeye", "record", "play", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT,
    )


@pytest.fixture
def recording(navlab_recording):
    return navlab_recording


def test_record_play_republishes_every_raw_message_and_a_subscriber_gets_them_all(recording):
    out = recording
    info = cli("record", "info", str(out))
    held = Counter()
    for line in info.stdout.splitlines():
        parts = line.split()
        if parts and parts[0].startswith("raw/"):
            held[parts[0][4:]] = int(parts[-1])
    assert sum(held.values()) > 1000
    port = free_port()
    player = play(
        str(out),
        "--speed",
        "4",
        "--namespace",
        "replay-test",
        "--listen",
        f"tcp/127.0.0.1:{port}",
        "--delay",
        "2",
    )
    got: Counter[str] = Counter()
    lock = threading.Lock()
    try:
        time.sleep(0.3)
        with Bus("listener", connect=[f"tcp/127.0.0.1:{port}"]) as bus:

            def count(sample):
                with lock:
                    got[str(sample.key_expr)[len("replay-test/") :]] += 1

            bus.keep(bus.session.declare_subscriber("replay-test/**", count))
            text = player.communicate(timeout=120)[0]
            time.sleep(0.5)  # the last samples in flight
    finally:
        player.kill()
    assert player.returncode == 0, text
    assert f"played {sum(held.values())} messages on {len(held)} keys" in text
    assert got == held  # every key, every message: none lost, none extra


def test_record_play_refuses_what_it_cannot_play(tmp_path):
    missing = cli("record", "play", str(tmp_path / "nope.mcap"))
    assert missing.returncode == 2 and "no such file" in missing.stderr
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    bad = cli("record", "play", str(junk), "--delay", "0")
    assert bad.returncode == 2 and "not a readable MCAP file" in bad.stderr


def test_record_play_live_serves_the_foxglove_websocket(recording):
    """--live: the Foxglove app's "Open connection" (here Foxglove's own client) finds the
    recording's views and messages, each decodable as the app decodes it."""
    from app_ws import ensure_client, unavailable_reason
    from test_live import check_views, watch

    if ensure_client() is None:
        pytest.skip(unavailable_reason)
    port = free_port()
    # at the recorded pace, after 2 s: the client starts and subscribes before the replay ends
    player = play(
        str(recording), "--speed", "1", "--live", "--live-port", str(port), "--delay", "2"
    )
    try:
        assert f"live: Foxglove WebSocket on ws://127.0.0.1:{port}" in player.stdout.readline()
        got = watch(f"ws://127.0.0.1:{port}", count=3, seconds=30)
        text = player.communicate(timeout=120)[0]
    finally:
        player.kill()
    check_views(got)
    assert all(s["status"] == "running" for s in got["/mission"][:3])
    assert player.returncode == 0, text
    assert "played" in text


def test_record_play_plays_every_part_of_a_restarted_recording_in_order(recording, tmp_path):
    for name in ("run.mcap", "run.part2.mcap"):
        (tmp_path / name).write_bytes(recording.read_bytes())
    raw = sum(
        int(line.split()[-1])
        for line in cli("record", "info", str(recording)).stdout.splitlines()
        if line.split() and line.split()[0].startswith("raw/")
    )
    player = play(str(tmp_path / "run.mcap"), "--speed", "1000", "--delay", "0")
    text = player.communicate(timeout=120)[0]
    assert player.returncode == 0, text
    assert "play run.mcap + run.part2.mcap at ×1000" in text
    assert f"played {2 * raw} messages" in text


def test_record_play_joins_a_tls_team_that_hears_it_and_refuses_a_team_without_certs(
    recording, tmp_path
):
    from conftest import shipped

    from base.bus import tls_endpoints
    from base.launchfile import load
    from base.messages import Mission
    from base.security import Security, team_names

    certs = tmp_path / "certs"
    fresh = tmp_path / "fresh.toml"
    fresh.write_text(shipped("navlab-secure.toml"))
    made = cli("certs", str(certs), "--launch", str(fresh))
    assert made.returncode == 0, made.stderr
    team = tmp_path / "secure.toml"
    team.write_text(fresh.read_text().replace("tls = true", f'tls = true\ncerts = "{certs}"'))
    refused = cli("record", "play", str(recording), "--launch", str(fresh))
    assert refused.returncode == 2 and "needs lasting certificates" in refused.stderr

    port = free_port()
    player = play(
        str(recording),
        *("--launch", str(team), "--namespace", "replay-tls", "--speed", "4", "--delay", "2"),
        *("--listen", f"tcp/127.0.0.1:{port}"),
    )
    config = load(team)
    names = team_names([r.id for r in config.robots], camera=False, recorder=True)
    heard: list[Mission] = []
    try:
        assert "play run.mcap" in player.stdout.readline()
        endpoint = tls_endpoints([f"tcp/127.0.0.1:{port}"])
        member = Security(certs, "recorder", names)
        with Bus("replay-tls", connect=endpoint, security=member) as bus:
            bus.subscribe("mission", Mission, lambda _key, m: heard.append(m))
            text = player.communicate(timeout=120)[0]
    finally:
        player.kill()
    assert player.returncode == 0, text
    assert len(heard) > 10 and heard[-1].status == "reached"
