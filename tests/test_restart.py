"""A coordinator that dies mid-mission: the launcher starts another, which carries on from
the checkpoint written before every step, to the very result of an undisturbed run."""

import json
import os
import random
import re
import signal
import subprocess
import sys
import time

from conftest import ROOT, launch
from test_processes import FAST, LAUNCH, start


def test_a_coordinator_sigkilled_at_random_moments_is_restarted_and_ends_the_same(tmp_path):
    calm = tmp_path / "calm.json"
    done = launch(str(LAUNCH / "navlab.toml"), *FAST, "--json", str(calm))
    assert done.returncode == 0, done.stdout[-2000:]
    rnd = random.Random(7)
    out = tmp_path / "killed.json"
    # 0.1 s of wall time a step: the kills land in the middle of the mission
    proc = start(
        str(LAUNCH / "navlab.toml"), "--world", "grid", "--speed", "60", "--json", str(out)
    )
    lines, pid, kills = [], None, 0
    try:
        for line in proc.stdout:
            lines.append(line)
            if m := re.match(r"started coordinator pid (\d+)", line) or re.search(
                r"restart: .* pid (\d+)", line
            ):
                pid = int(m.group(1))
            # the first kill once the mission runs, the second soon after the first resumed
            due = line.startswith("step 10:") or "resuming from the checkpoint" in line
            if due and pid is not None and kills < 2:
                time.sleep(rnd.uniform(0.0, 0.8))  # into some step
                os.kill(pid, signal.SIGKILL)
                kills += 1
        proc.wait(timeout=120)
    finally:
        proc.kill()
    text = "".join(lines)
    assert proc.returncode == 0, text[-3000:]
    assert text.count("restart: the coordinator exited with status -9") == 2, text[-3000:]
    assert len(re.findall(r"resuming from the checkpoint before step \d+", text)) == 2
    calm_run, killed_run = json.loads(calm.read_text()), json.loads(out.read_text())
    for key in ("status", "N", "PA", "NA", "steps", "eta", "known"):
        assert killed_run[key] == calm_run[key], key  # as if nothing had happened


def test_a_short_soak_draws_faults_and_tabulates_the_mission(tmp_path):
    """One mission of `seeingeye soak` (the README's table is its 50)."""
    out = tmp_path / "soak.json"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "seeingeye",
            "soak",
            "--missions",
            "1",
            "--seed",
            "1",
            "--json",
            str(out),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-2000:]
    assert "1 of 1 missions completed" in done.stdout
    rows = json.loads(out.read_text())["missions"]
    assert [r["status"] for r in rows] == ["reached"]
    assert all(r["faults"] for r in rows)  # every mission had at least one fault


def test_the_soak_draws_cut_links_only_where_the_mission_can_survive_them():
    """A cut link goes to coordinator-mode missions with two observers or more (one on each
    side), to lab2 (observers) or lab3 (observers and the actor), never with garbage (its
    session is outside the namespaces)."""
    import random

    from seeingeye.commands.soak import _faults

    drawn, hosts = 0, set()
    for seed in range(300):
        rnd = random.Random(seed)
        for mission, observers in (
            ("navlab.toml", ["obs1", "obs2", "obs3"]),
            ("navlab-1.toml", ["obs1"]),
            ("navlab-auction.toml", ["obs1", "obs2", "obs3"]),
        ):
            names, _tables, cut = _faults(rnd, mission, observers, cuts=True)
            if cut is None:
                assert not any(n.startswith("cut") for n in names)
                continue
            drawn += 1
            assert mission == "navlab.toml", mission
            step, seconds, host = cut
            hosts.add(host)
            assert step in (10, 20, 30) and 2.0 <= seconds <= 5.0
            assert "garbage" not in names and names[-1].startswith(f"cut lab{host} ")
        assert _faults(random.Random(seed), "navlab.toml", ["obs1", "obs2"], cuts=False)[2] is None
    assert drawn > 30 and hosts == {2, 3}


def test_a_coordinator_that_ended_the_mission_is_not_restarted_even_if_its_last_words_were_lost(
    tmp_path,
):
    """The coordinator writes its final state beside the checkpoint; the launcher takes a
    coordinator that exited with one as the mission's end (once, with lab2 cut, the final
    message never reached the launcher, which then restarted the ended mission ten times)."""
    from types import SimpleNamespace

    from seeingeye.commands.launch import ended

    checkpoint = tmp_path / "coordinator.checkpoint.json"
    coordinator = SimpleNamespace(
        argv=["python", "-m", "coordinator", "--checkpoint", str(checkpoint)], output=checkpoint
    )
    assert ended(coordinator) is None  # died mid-mission: restart it
    checkpoint.with_name(checkpoint.name + ".final").write_text(
        json.dumps(
            {"step": 13, "status": "actor-lost", "eta": 17.2, "alive": [], "lost": ["actor"]}
        )
    )
    mission = ended(coordinator)
    assert mission is not None and (mission.status, mission.step) == ("actor-lost", 13)
