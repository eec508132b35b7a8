"""Processes that die mid-mission: the launcher starts the coordinator again (it carries on
from the checkpoint written before every step, to the very result of an undisturbed run), the
camera (it takes up its tracks) and the router (every client comes back); a dead world is
said as such."""

import json
import os
import random
import re
import signal
import subprocess
import sys
import time

import pytest
from conftest import ROOT, launch, shipped, tours_text
from test_processes import FAST, LAUNCH, capped, start


def test_a_coordinator_sigkilled_at_random_moments_is_restarted_and_ends_the_same(tmp_path):
    calm = tmp_path / "calm.json"
    done = launch(str(LAUNCH / "navlab-paper.toml"), *FAST, "--json", str(calm))
    assert done.returncode == 0, done.stdout[-2000:]
    rnd = random.Random(7)
    out = tmp_path / "killed.json"
    # 0.1 s of wall time a step: the kills land in the middle of the mission
    proc = start(
        str(LAUNCH / "navlab-paper.toml"), "--world", "grid", "--speed", "60", "--json", str(out)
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
    # the first from the standby (imported, waiting since the mission's first step); the
    # second, within 3 s of that, before the next standby is started, by a new process
    first, second = text.split("restart:")[1:3]
    assert "from the standby" in first.splitlines()[0], text[-3000:]
    assert "from the standby" not in second.splitlines()[0], text[-3000:]
    assert len(re.findall(r"resuming from the checkpoint before step \d+", text)) == 2
    calm_run, killed_run = json.loads(calm.read_text()), json.loads(out.read_text())
    for key in ("status", "N", "PA", "NA", "steps", "eta", "known"):
        # as if nothing had happened (the launcher's output, to tell a rare miss apart)
        assert killed_run[key] == calm_run[key], (key, text[-6000:])


KILLS = "".join(f'\n[[fault]]\nat_step = {step}\nkill = "coordinator"\n' for step in (12, 30))


def test_a_tours_mission_whose_coordinator_is_killed_twice_ends_the_same(tmp_path):
    """CP's tours keep last step's targets first (the commitment): a coordinator restarted
    from its checkpoint, twice, must pick them up and end the mission step for step as an
    undisturbed one does."""
    runs = {}
    for name, faults in (("calm", ""), ("killed", KILLS)):
        path = tmp_path / f"{name}.toml"
        path.write_text(tours_text() + faults)
        out = tmp_path / f"{name}.json"
        done = launch(str(path), *FAST, "--json", str(out))
        assert done.returncode == 0 and "mission explored" in done.stdout, done.stdout[-2000:]
        runs[name] = json.loads(out.read_text()), done.stdout
    (calm, _), (killed, text) = runs["calm"], runs["killed"]
    assert text.count("restart: the coordinator exited with status -9") == 2, text[-3000:]
    assert len(re.findall(r"resuming from the checkpoint before step \d+", text)) == 2
    for key in ("status", "N", "steps", "eta", "known"):
        assert killed[key] == calm[key], key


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

    drawn, hosts, missions = 0, set(), set()
    for seed in range(300):
        rnd = random.Random(seed)
        for mission, observers in (
            ("navlab-paper.toml", ["obs1", "obs2", "obs3"]),
            ("navlab-1.toml", ["obs1"]),
            ("navlab-auction.toml", ["obs1", "obs2", "obs3"]),
        ):
            names, _tables, cut = _faults(rnd, mission, observers, cuts=True)
            if cut is None:
                assert not any(n.startswith("cut") for n in names)
                continue
            drawn += 1
            missions.add(mission)
            assert mission != "navlab-1.toml"  # an observer on either side of the cut
            step, seconds, host = cut
            hosts.add(host)
            assert step in (10, 20, 30) and 2.0 <= seconds <= 5.0
            assert "garbage" not in names and names[-1].startswith(f"cut lab{host} ")
        assert (
            _faults(random.Random(seed), "navlab-paper.toml", ["obs1", "obs2"], cuts=False)[2]
            is None
        )
    assert drawn > 30 and hosts == {2, 3}
    assert missions == {"navlab-paper.toml", "navlab-auction.toml"}  # the auction's peers too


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


def test_a_camera_sigkilled_mid_mission_is_restarted_takes_up_its_tracks_and_loses_no_robot(
    tmp_path,
):
    path = capped(
        LAUNCH / "navlab-camera.toml", 16, tmp_path, '\n[[fault]]\nat_step = 6\nkill = "camera"\n'
    )
    done = launch(str(path), timeout=400)
    text = done.stdout
    assert "mission max-steps: 16 steps" in text and "robots lost: none" in text, text[-3000:]
    assert "restart: the camera exited with status -9" in text
    # every robot where it held: tracked again from the last poses, none asked to light up
    assert re.search(
        r"taken up from the last poses \(\d+ ms old\): actor, obs1, obs2, obs3; "
        r"to light up: none",
        text,
    ), text[-3000:]
    # from the standby the camera is back within a second; if it was still down when a step's
    # commands were due, the coordinator held that step until it was back
    # (tests/test_referee.py holds the rule to it on its own)
    if re.search(r"before step \d+: the camera is down: every robot holds", text):
        assert re.search(r"the camera is back after [\d.]+ s", text)
    # the new camera kept every robot's identity: no pose nearer another robot than its own
    figures = re.findall(r"camera: (\d+) frames .*identity: (\d+) poses .*, (\d+) nearer", text)
    assert figures and all(int(mistaken) == 0 for *_, mistaken in figures), figures


def test_a_router_sigkilled_mid_mission_is_restarted_and_every_client_comes_back(tmp_path):
    path = tmp_path / "router.toml"
    path.write_text(shipped("navlab-secure.toml") + '\n[[fault]]\nat_step = 20\nkill = "router"\n')
    done = launch(str(path), *FAST, timeout=300)
    text = done.stdout
    assert done.returncode == 0 and "mission reached" in text, text[-3000:]
    assert "restart: the router exited with status -9" in text
    assert "robots lost: none" in text  # each lost with its link, and back with it
    assert text.count("listening on tls/127.0.0.1:") == 2  # on the run's endpoint again
    port = set(re.findall(r"listening on tls/127.0.0.1:(\d+)", text))
    assert len(port) == 1


def test_a_dead_world_ends_the_mission_in_one_line_with_its_own_status(tmp_path):
    path = tmp_path / "world.toml"
    path.write_text(shipped("navlab-paper.toml") + '\n[[fault]]\nat_step = 10\nkill = "world"\n')
    done = launch(str(path), *FAST, timeout=300)
    assert done.returncode == 3, done.stdout[-3000:]
    assert "launch: the world exited with status -9: the mission cannot go on" in done.stdout
    assert "mission reached" not in done.stdout


def test_a_kill_of_a_process_the_mission_does_not_run_is_refused(tmp_path):
    from base.errors import InputError
    from base.launchfile import load

    for kill, why in [("camera", "runs no camera process"), ("router", "starts a router only")]:
        path = tmp_path / f"{kill}.toml"
        path.write_text(
            shipped("navlab-paper.toml") + f'\n[[fault]]\nat_step = 3\nkill = "{kill}"\n'
        )
        with pytest.raises(InputError, match=why):
            load(path)


def test_the_soak_kills_a_service_only_where_the_mission_runs_it_and_times_its_return():
    import random

    from seeingeye.commands.soak import Result, Watch, _faults

    services = {}
    for seed in range(200):
        for mission in ("navlab-paper.toml", "navlab-secure.toml", "navlab-camera.toml"):
            names, tables, cut = _faults(random.Random(seed), mission, ["obs1", "obs2"], True)
            for service in ("camera", "router"):
                if any(n.startswith(f"kill {service}") for n in names):
                    services.setdefault(service, set()).add(mission)
                    assert f'kill = "{service}"' in tables
            if mission != "navlab-paper.toml":
                assert cut is None  # their own topology stays
            assert names, (seed, mission)  # every mission has a fault
    assert services == {"camera": {"navlab-camera.toml"}, "router": {"navlab-secure.toml"}}

    result = Result("navlab-camera.toml", ["kill camera at 8"])
    watch = Watch(result, frozenset())
    for line in [
        "fault: step 8: SIGKILL camera (pid 1)",
        "restart: the camera exited with status -9; started it again, pid 2",
        "[camera] 01:02:03.456 INFO camera: taken up from the last poses (90 ms old): obs1",
        "mission reached: 85 steps, actor moves (PA) 58, η 94.4 %, robots lost: none",
    ]:
        watch.line(line)
    assert list(result.recovery) == ["camera"] and len(result.recovery["camera"]) == 1
    assert result.status == "reached" and result.steps == 85 and result.lost == []
    # an auction peer killed counts as a "peer" and is back when a live peer takes it back;
    # an observer killed under a coordinator is no service: it does not come back
    for mission, back in (("navlab-auction.toml", ["peer"]), ("navlab-paper.toml", [])):
        result = Result(mission, ["kill obs1 at 5"])
        watch = Watch(result, frozenset())
        for line in [
            "fault: step 5: SIGKILL obs1 (pid 1)",
            "restart: the obs1 exited with status -9; started it again, pid 2, to rejoin",
            "[obs2] 01:02:03.456 WARNING coordinator: step 12: obs1 is back: it rejoins at (3, 4)",
        ]:
            watch.line(line)
        assert list(result.recovery) == back, mission


def test_the_checkpoint_appends_its_history_and_reads_back_what_its_state_counts(tmp_path):
    """The coordinator's checkpoint: the state replaced whole, the history a line a step. A
    torn last line (death mid-append) is dropped; a history shorter than the state counts is
    no checkpoint at all."""
    import numpy as np

    from coordinator.mission import Outcome, Progress
    from coordinator.process import Checkpoints

    path = tmp_path / "coordinator.checkpoint.json"
    journal = Checkpoints(str(path))
    assert journal.read() is None
    progress = Progress.first((4, 5), Outcome({"obs1": (0, 0)}, [(0, 0, 0)]), ["obs1"])
    for step in range(1, 6):
        progress.carried_out(
            Outcome({"obs1": (0, step % 5)}, [(1, step % 5, 0)]), {}, ["obs1"], None
        )
        journal.write({"progress": progress.to_json(), "referee": {"step": step}})
    assert len(journal.steps.read_text().splitlines()) == 6  # the start and five steps
    with journal.steps.open("a") as f:
        f.write('[{"obs1": "0 ')  # torn
    again = Checkpoints(str(path))
    saved = again.read()
    assert saved is not None and saved["referee"] == {"step": 5}
    back = Progress.from_json(saved["progress"])
    assert back.positions == progress.positions and back.eta == progress.eta
    assert back.gamma == progress.gamma and np.array_equal(back.known, progress.known)
    assert len(again.steps.read_text().splitlines()) == 6  # the torn line is gone
    assert "changes" not in json.loads(path.read_text())["progress"]  # the map: a line a step
    # the resumed loop goes on writing (its changes from the map it was resumed with)
    back.carried_out(Outcome({"obs1": (3, 3)}, [(3, 3, 0), (3, 4, 1)]), {}, ["obs1"], None)
    again.write({"progress": back.to_json(), "referee": {"step": 6}})
    third = Checkpoints(str(path)).read()
    assert third is not None and third["referee"] == {"step": 6}
    resumed = Progress.from_json(third["progress"])
    assert np.array_equal(resumed.known, back.known) and resumed.known[3, 4] == 1
    lines = again.steps.read_text().splitlines()
    assert len(lines) == 7
    written = {item.split(" ")[0] for item in json.loads(lines[-1])[-1].split(";")}
    assert written == {str(3 * 5 + 3), str(3 * 5 + 4)}  # the two cells it sensed, not the map
    # a row that is JSON but no map change (a cell off the map, a state of none): no
    # checkpoint, never a crash of the coordinator taking it up nor a map silently wrong
    good = again.steps.read_text()
    for bad in ("20 1", "-1 1", "18 300", "18 5", "18 x"):  # 4 x 5 cells
        row = json.loads(lines[-1])
        row[-1] = bad
        again.steps.write_text("\n".join([*lines[:-1], json.dumps(row)]) + "\n")
        assert Checkpoints(str(path)).read() is None, bad
    again.steps.write_text(good)
    assert Checkpoints(str(path)).read() is not None
    again.steps.write_text("\n".join(again.steps.read_text().splitlines()[:3]) + "\n")
    assert Checkpoints(str(path)).read() is None  # three of seven steps: start afresh
