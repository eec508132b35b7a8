"""Links as lossy as real Bluetooth (issue 35, item 2): the fault model alone, then missions
over it, judged from the world's own log (contacts, outages) and the coordinator's."""

from __future__ import annotations

import re
import statistics

import pytest
from conftest import LAUNCH, launch

from base.errors import InputError
from base.launchfile import load, with_settings
from sim.radio import PERFECT, LinkFaults, Radio


def test_bytes_come_late_in_order_some_lost_some_garbled():
    radio = Radio(LinkFaults(latency=0.02, jitter=0.015, loss=0.01, corruption=0.01,
                             outage=0.0, outage_every=0.0), speed=2.0, seed=1)  # fmt: skip
    sent = bytes(range(256)) * 40
    gap = 0.05  # seconds between chunks: more than a chunk's delay, so each comes alone
    chunks = [sent[i : i + 64] for i in range(0, len(sent), 64)]
    got, delays = bytearray(), []
    for n, chunk in enumerate(chunks):
        radio.send("up", chunk, now=n * gap)
        t = radio.next_due()
        assert t is not None and radio.due("up", t - 1e-9) == b""
        got += radio.due("up", t)
        delays.append(t - n * gap)
    assert len(sent) - len(got) == radio.lost
    assert 0.005 < radio.lost / len(sent) < 0.015 and 0.005 < radio.garbled / len(sent) < 0.015
    # latency 20 ms ± 15 ms of world time at speed 2: 2.5 to 17.5 ms of wall time each
    assert min(delays) >= 0.0025 - 1e-9 and max(delays) <= 0.0175 + 1e-9
    assert abs(statistics.mean(delays) - 0.010) < 0.001
    # bytes sent close together keep their order, whatever each one's draw
    clean = Radio(LinkFaults(0.02, 0.015, 0.0, 0.0, 0.0, 0.0), speed=2.0, seed=2)
    for i in range(50):
        clean.send("down", bytes([i]), now=10.0 + i * 1e-4)
    assert clean.due("down", 11.0) == bytes(range(50))


def test_an_outage_lets_nothing_through_and_ends():
    radio = Radio(PERFECT, speed=10.0, seed=0)
    radio.cut(start=1.0, seconds=5.0)  # world seconds: half a second of wall time
    radio.send("up", b"D,100,100\r", now=1.1)
    assert radio.due("up", 2.0) == b"" and radio.blocked == 10
    assert radio.down(1.4) and not radio.down(1.6)
    radio.send("up", b"S\r", now=1.6)
    assert radio.due("up", 1.6) == b"S\r"


def test_random_outages_come_as_often_and_last_as_long_as_said():
    radio = Radio(LinkFaults(outage=2.0, outage_every=20.0), speed=1.0, seed=3)
    down = sum(radio.down(t / 10) for t in range(10 * 20_000))  # 20,000 s, sampled every 0.1 s
    assert 0.07 < down / 200_000 < 0.12  # 2 s out of every 22 on average: 9 %


def test_a_link_table_is_checked(tmp_path):
    path = tmp_path / "l.toml"
    base = with_settings(LAUNCH / "navlab.toml")
    path.write_text(base + "\n[link]\n")
    assert load(path).link == {
        "latency": 0.02, "jitter": 0.015, "loss": 1e-4, "corruption": 1e-4, "outage": 1.5,
        "outage_every": 120.0,
    }  # fmt: skip
    for table, message in (
        ("[link]\nloss = 2\n", "loss must be a number in [0, 0.5]"),
        ("[link]\nlatency = 0.01\njitter = 0.02\n", "jitter must not exceed latency"),
        ("[link]\nrange = 1\n", "[link] may hold"),
    ):
        path.write_text(base + "\n" + table)
        with pytest.raises(InputError, match=re.escape(message)):
            load(path)


def test_a_mission_over_a_lossy_link_with_a_robot_cut_off_for_a_while(tmp_path):
    """The default lossy link (a loaded piconet) for every robot, and obs2's link out for
    20 s of world time (1.3 s of wall time at speed 15) from the middle of step 8: obs2 finds
    it cannot stop its robot and says so, the coordinator makes it lost and its cells
    obstacles while it drives on blind, the launcher stops it once the link is back, and it
    rejoins. The goal is reached and no robot touches anything (the world says every contact)."""
    path = tmp_path / "lossy.toml"
    path.write_text(
        with_settings(LAUNCH / "navlab.toml", max_steps=200)
        + '\n[link]\n\n[[fault]]\nat_step = 8\ncut = "obs2"\nseconds = 20.0\n'
    )
    done = launch(str(path), "--speed", "15", timeout=300)
    out = done.stdout
    assert done.returncode == 0 and "mission reached" in out, out[-3000:]
    assert "obs2's link is cut for 20.0 s" in out
    assert re.search(r"\[world\].*obs2's link is out", out) and re.search(
        r"\[world\].*obs2's link is back", out
    )
    assert re.search(r"coordinator: step \d+: obs2's link is down: lost until it is back", out), (
        out[-3000:]
    )
    assert re.search(r"coordinator: step \d+: obs2 is back: it rejoins", out), out[-3000:]
    assert "robots lost: none" in out
    assert "touched something" not in out, out[-3000:]
    assert re.search(r"the links: obs1 \d+ bytes lost, \d+ garbled", out)
    assert "at the end, every robot stopped" in out
