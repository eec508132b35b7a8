"""Whole missions through real processes over Zenoh on loopback, started by the launcher."""

import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import FAST, LAUNCH, ROOT, grid, launch, shipped

from base.bus import Bus
from base.launchfile import load, with_settings
from base.messages import Report
from base.scenario import Scenario
from coordinator.mission import run_json
from sim.stepsim import run

# real motion with headroom: at the demo's speed 30, a recorder and a busy CI machine can
# leave control samples late enough for robots to miss cells (README, bench motion)
PHYSICS = ("--speed", "15")
# a step's figures equal the step simulator's only when no deadline bites: a busy machine
# may keep a report seconds late, and the coordinator then counts a missed one
PATIENT = "report_timeout = 60.0\n"
ROBOTS = ("obs1", "obs2", "obs3", "actor")


def start(*args: str) -> subprocess.Popen:
    """The launcher as a child whose output the test reads line by line."""
    return subprocess.Popen(
        [sys.executable, "-m", "seeingeye", "launch", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT,
    )


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "seeingeye", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
    )


#: The paper's rules, for tests whose fault needs the paper's longer mission.
PAPER_RULES = {"algorithm": "C", "alpha": 30.0, "actor": "MA"}


def capped(
    launch_file: Path, max_steps: int, folder: Path, extra: str = "", **settings: object
) -> Path:
    """A copy of a shipped launch file that stops after `max_steps` (the slow worlds' tests
    check what happens around a fault, not the whole mission, which other tests cover), with
    more top-level `settings` if given."""
    path = folder / launch_file.name
    path.write_text(with_settings(launch_file, max_steps=max_steps, **settings) + extra)
    return path


def assert_all_gone(pids: list[int]) -> None:
    for pid in pids:  # every child is gone: no orphan keeps running
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


@pytest.mark.parametrize("world, ours", [("grid", False), ("physics", False), ("grid", True)])
def test_the_processes_follow_the_step_simulator_step_by_step(world, ours, tmp_path):
    """With physics too: every robot reaches every commanded cell, so the plan is the same
    (the whole mission in the grid world, its first 40 steps with physics: the lab loop's
    test runs a whole physics mission). Ours: CP and OA, whose targets the coordinator
    carries from step to step."""
    out = tmp_path / "run.json"
    steps = 400 if world == "grid" else 40
    path = tmp_path / "navlab-paper.toml"
    text = shipped("navlab-paper.toml").replace("max_steps = 400", f"max_steps = {steps}")
    if ours:
        text = text.replace('algorithm = "C"', 'algorithm = "CP"')
        text = text.replace('actor = "MA"', 'actor = "OA"')
    path.write_text((PATIENT if world == "grid" else "") + text)
    clock = FAST if world == "grid" else PHYSICS
    done = launch(str(path), *clock, "--json", str(out))
    assert done.returncode == (0 if world == "grid" else 1), done.stdout[-2000:]
    assert ("mission reached" if world == "grid" else "mission max-steps: 40") in done.stdout
    for name in ("world", "obs1", "obs2", "obs3", "actor", "coordinator"):
        assert re.search(rf"started {name} pid \d+", done.stdout)
    processes = json.loads(out.read_text())
    config = load(path)
    assert (config.policy.algorithm, config.policy.actor) == (("CP", "OA") if ours else ("C", "MA"))
    scenario = Scenario(
        config.truth(),
        tuple(r.start for r in config.observers),
        config.actor_robot.start,
        config.goal,
    )
    alone = run_json(run(scenario, config.policy, max_steps=config.max_steps), True)
    assert processes["steps"] == alone["steps"]
    assert processes["NA"] == alone["NA"] and processes["PA"] == alone["PA"]
    assert processes["known"] == alone["known"]
    if world == "physics":
        logged = r"\[world\] \d\d:\d\d:\d\d\.\d{3} INFO world: physics on 20 × 27 cells"
        assert re.search(logged, done.stdout)  # time, level, process: every log line's shape
        assert "at the end, every robot stopped" in done.stdout


def test_a_scripted_kill_costs_the_mission_one_observer_not_the_goal():
    done = launch(str(LAUNCH / "navlab-fault.toml"), *FAST)
    assert done.returncode == 0, done.stdout[-2000:]
    assert "fault: step 20: SIGKILL obs2" in done.stdout
    assert "robots lost: obs2" in done.stdout
    # it dies while step 20 is carried out; a slow launcher may land it one step later
    gone = re.search(r"step (\d+): obs2 is gone", done.stdout)
    assert gone and int(gone.group(1)) in (20, 21), done.stdout[-2000:]


def test_kill_minus_9_from_outside_mid_mission():
    proc = start(str(LAUNCH / "navlab-paper.toml"), "--world", "grid", "--speed", "150")
    lines: list[str] = []
    try:
        pid = None
        for line in proc.stdout:
            lines.append(line)
            if m := re.match(r"started obs3 pid (\d+)", line):
                pid = int(m.group(1))
            if line.startswith("step 10:"):
                break
        assert pid is not None, "".join(lines)
        os.kill(pid, signal.SIGKILL)
        rest = proc.communicate(timeout=120)[0]
    finally:
        proc.kill()
    out = "".join(lines) + rest
    assert proc.returncode == 0, out[-2000:]
    assert "obs3 is gone (liveliness)" in out
    assert "robots lost: obs3" in out


def test_garbage_on_every_key_never_stops_the_mission():
    proc = start(str(LAUNCH / "navlab-paper.toml"), *FAST)
    stop = threading.Event()
    sent = [0]
    try:
        namespace = endpoint = None
        for line in proc.stdout:
            if m := re.match(r"namespace (\S+) endpoint (\S+)", line):
                namespace, endpoint = m.groups()
                break
        assert namespace and endpoint

        def spew() -> None:
            keys = ["mission", "world/map"] + [
                f"robot/{r}/{k}"
                for r in ("obs1", "obs2", "obs3", "actor")
                for k in ("cmd", "report", "pose", "goto")
            ]
            with Bus(namespace, connect=[endpoint]) as bus:
                while not stop.is_set():
                    for key in keys:
                        bus.session.put(bus.key(key), os.urandom(sent[0] % 40))
                        sent[0] += 1
                    # well-typed but impossible: cells off the map, a state of 7
                    forged = Report("obs1", sent[0] % 50, (25, 3), True, [(25, 3, 0), (1, 1, 7)])
                    bus.publish("robot/obs1/report", forged)
                    time.sleep(0.005)

        spewer = threading.Thread(target=spew, daemon=True)
        spewer.start()
        out = proc.communicate(timeout=120)[0]
    finally:
        stop.set()
        proc.kill()
    assert proc.returncode == 0, out[-2000:]
    assert "mission reached" in out
    assert sent[0] > 1000
    assert "dropped a message on" in out  # counted and logged, once per key
    assert "refused a report off the map or with a bad state" in out


def test_a_mission_whose_observers_all_die_ends_with_a_clear_status(tmp_path):
    text = shipped("navlab-1.toml")
    path = tmp_path / "doomed.toml"
    path.write_text(text + '\n[[fault]]\nat_step = 3\nkill = "obs1"\n')
    done = launch(str(path), *FAST)
    assert done.returncode == 1
    assert "mission no-observers" in done.stdout


BAD = [
    ("unknown key", "colour = 'red'\n", "unknown key 'colour'"),
    ("missing map", "", "cannot read"),
    ("on an obstacle", "", "robot obs1's start ⟨1, 6⟩ is an obstacle"),
    ("duplicate ids", "", "robot id 'obs1' is used twice"),
    ("bad fault", "[[fault]]\nat_step = 1\nkill = 'nobody'\n", "kills 'nobody'"),
    ("port taken", "port = TAKEN\n", "is already taken"),
    ("infinite step", "step_time = inf\n", "step_time must be a number in (0, 3600]"),
    ("Tc above T", "step_time = 1.0\ncontrol_period = 2.0\n", "must not exceed step_time"),
    ("reserved id", "", "robot id 'coordinator' is the name of a process"),
    ("bad world", "world = 'moon'\n", "world must be one of physics, grid or a plug-in"),
    ("physics too fast", "speed = 300.0\n", "lower the speed (at most 50)"),
    ("Tc too long", "control_period = 1.0\n", "Tc) must be at most 0.5 s"),
    ("bad noise", "pose_noise = -1\n", "pose_noise must be a number in [0, 0.02]"),
    ("camera key", "[camera_gps]\nzoom = 2\n", "'zoom' is not one of them"),
    ("real camera, sim robots", "camera = 'real'\n", 'camera = "real" sees only real e-pucks'),
    (
        "points in a line",
        "[camera_gps]\npoints = [[0, 0, 0, 0], [9, 0, 0.1, 0], [18, 0, 0.2, 0], [27, 0, 0.3, 0]]\n",
        "[camera_gps] camera_points: these points fix no homography",
    ),
]


@pytest.mark.parametrize(("case", "extra", "message"), BAD, ids=[b[0] for b in BAD])
def test_a_bad_launch_file_is_one_line_and_status_2_before_anything_starts(
    case, extra, message, tmp_path
):
    map_path = "maps/nope.txt" if case == "missing map" else "maps/navlab.txt"
    robots = [("obs1", "observer", "[4, 3]"), ("actor", "actor", "[2, 2]")]
    if case == "on an obstacle":
        robots[0] = ("obs1", "observer", "[1, 6]")
    if case == "duplicate ids":
        robots.append(("obs1", "observer", "[6, 3]"))
    if case == "reserved id":
        robots[0] = ("coordinator", "observer", "[4, 3]")
    text = f'map = "{ROOT / map_path}"\ngoal = [9, 15]\n{extra}'
    holder = socket.socket()
    holder.bind(("127.0.0.1", 0))
    holder.listen()
    text = text.replace("TAKEN", str(holder.getsockname()[1]))
    for rid, role, start in robots:
        text += f'[[robot]]\nid = "{rid}"\nrole = "{role}"\nstart = {start}\n'
    path = tmp_path / "bad.toml"
    path.write_text(text)
    done = launch(str(path))
    holder.close()
    assert done.returncode == 2
    assert "started" not in done.stdout
    assert done.stderr.count("\n") == 1 and message in done.stderr, done.stderr


def test_bad_bytes_namespaces_and_outputs_are_refused_before_anything_starts(tmp_path):
    raw = tmp_path / "raw.toml"
    raw.write_bytes(b'map = "\xff\xfe"\n')
    blocker = tmp_path / "file"
    blocker.write_text("")
    navlab = str(LAUNCH / "navlab-1.toml")
    for args, message in [
        ([str(raw)], "not UTF-8 text"),
        ([navlab, "--namespace", "a*"], "--namespace 'a*'"),
        ([navlab, "--namespace", "x//y"], "--namespace 'x//y'"),
        ([navlab, "--json", str(blocker / "run.json")], "cannot write the run's JSON"),
    ]:
        done = launch(*args)
        assert done.returncode == 2, (args, done.stderr)
        assert message in done.stderr and done.stderr.count("\n") == 1
        assert "started" not in done.stdout


def test_sigterm_while_the_launcher_is_starting_leaves_nothing_behind():
    proc = start(str(LAUNCH / "navlab-6.toml"))
    pids = []
    try:
        for line in proc.stdout:
            if m := re.match(r"started \S+ pid (\d+)", line):
                pids.append(int(m.group(1)))
                if len(pids) == 3:  # mid-start: more children are still to come
                    proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
    finally:
        proc.kill()
    assert pids
    assert_all_gone(pids)


def test_record_info_and_recover_on_files_cut_anywhere(tmp_path):
    out = tmp_path / "run.mcap"
    assert launch(str(LAUNCH / "navlab-1.toml"), *FAST, "--record", str(out)).returncode == 0
    data = out.read_bytes()
    for cut in (8, 50, 700, 5000, len(data) // 3, len(data) // 2, len(data) - 7):
        piece = tmp_path / f"cut{cut}.mcap"
        piece.write_bytes(data[:cut])
        for verb in ("info", "recover"):
            done = cli("record", verb, str(piece))
            assert done.returncode in (0, 2), (cut, verb, done.stderr)
            assert "Traceback" not in done.stderr
    same = cli("record", "recover", str(out), "--out", str(out))
    assert same.returncode == 2 and out.read_bytes() == data  # the input is never destroyed


def test_the_shipped_foxglove_layout_is_the_generated_one():
    from seeingeye.commands.record import layout_json

    shipped = json.loads((LAUNCH / "foxglove-layout.json").read_text())
    assert shipped == json.loads(layout_json())
    assert "/views/map" in shipped["content"]["items"][0]["content"]["config"]["topics"]


def test_the_shipped_launch_files_load():
    for path in sorted(LAUNCH.glob("*.toml")):
        config = load(path)
        big = path.name == "scale-20.toml"
        assert config.robots and config.truth().shape == ((100, 100) if big else (20, 27))
    assert grid("..").shape == (1, 2)


def test_a_recorder_killed_mid_mission_leaves_a_readable_file(tmp_path):
    out = tmp_path / "cut.mcap"
    proc = start(
        str(LAUNCH / "navlab-paper.toml"), "--world", "grid", "--speed", "100", "--record", str(out)
    )
    try:
        pid = None
        for line in proc.stdout:
            if m := re.match(r"started recorder pid (\d+)", line):
                pid = int(m.group(1))
            if line.startswith("step 30:"):
                break
        assert pid is not None
        time.sleep(1.5)  # past at least one flush
        os.kill(pid, signal.SIGKILL)
        rest = proc.communicate(timeout=120)[0]
    finally:
        proc.kill()
    assert proc.returncode == 0, rest[-2000:]  # the mission does not care
    # the launcher started another recorder, which went on in a new part, finished whole
    assert re.search(r"restart: the recorder exited with status -9; .*cut\.part2\.mcap", rest)
    part = tmp_path / "cut.part2.mcap"
    second = cli("record", "info", str(part))
    assert "the file was cut" not in second.stdout and "/mission" in second.stdout
    info = cli("record", "info", str(out))
    assert info.returncode == 0, info.stderr
    assert "the file was cut" in info.stdout
    assert re.search(
        r"parts of this recording \(`record play` plays them all, in order\):\n"
        r"  cut\.mcap: \d+ messages, cut\n"
        r"  cut\.part2\.mcap: \d+ messages\n",
        info.stdout,
    ), info.stdout
    total = int(re.search(r"(\d+) messages", info.stdout).group(1))
    assert total > 500
    fixed = tmp_path / "fixed.mcap"
    done = cli("record", "recover", str(out), "--out", str(fixed))
    assert done.returncode == 0, done.stderr
    from mcap.reader import make_reader

    with fixed.open("rb") as f:
        stats = make_reader(f).get_summary().statistics
    assert stats.message_count == total  # indexed now, nothing readable lost


def test_sigterm_to_the_launcher_stops_every_process_and_every_robot():
    """Mid-mission, with physics: the agents stop their robots on SIGTERM before the world
    goes, so no virtual e-puck is left driving."""
    proc = start(str(LAUNCH / "navlab-paper.toml"))
    pids = []
    try:
        for line in proc.stdout:
            if m := re.match(r"started \S+ pid (\d+)|standby pid (\d+)", line):
                pids.append(int(m.group(1) or m.group(2)))
            if line.startswith("step 10:"):
                break
        assert len(pids) == 7  # the world, four agents, the coordinator, a standby
        time.sleep(0.1)  # halfway through a step: the robots are moving
        proc.send_signal(signal.SIGTERM)
        rest = proc.communicate(timeout=60)[0]
    finally:
        proc.kill()
    assert proc.returncode != 0
    assert_all_gone(pids)
    assert "at the end, every robot stopped" in rest, rest[-2000:]


@pytest.mark.parametrize("world", ["grid", "physics"])
def test_a_trapped_observer_is_declared_stuck_and_the_mission_goes_on(world, tmp_path):
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
    from mcap.reader import make_reader

    from seeingeye.views import STUCK_COLOUR

    out = tmp_path / "trap.mcap"
    if world == "grid":  # the whole mission
        done = launch(str(LAUNCH / "navlab-trap.toml"), *FAST, "--record", str(out))
        assert done.returncode == 0, done.stdout[-2000:]
    else:  # trapped at step 15, stuck 5 failed moves later, then 10 steps more
        trap = capped(LAUNCH / "navlab-trap.toml", 30, tmp_path)
        done = launch(str(trap), *PHYSICS, "--record", str(out))
        assert "mission max-steps: 30 steps" in done.stdout, done.stdout[-2000:]
    assert "obs1 failed to move 5 times: stuck" in done.stdout
    assert re.search(r"robots lost: .*obs1", done.stdout)
    missions, scene = [], None
    with out.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages(
            topics=["/mission", "/views/robots"]
        ):
            if channel.topic == "/mission":
                missions.append(json.loads(message.data))
            else:
                scene = SceneUpdate.FromString(message.data)
    running = [m for m in missions if m["status"] == "running" and m["stuck"]]
    assert running and all(m["stuck"] == ["obs1"] and "obs1" in m["lost"] for m in running)
    assert all("obs1" not in m["alive"] for m in running)  # its process lives, the robot is lost
    assert missions[-1]["stuck"] == ["obs1"]
    assert scene is not None  # the last scene shows obs1, and only obs1, in the stuck colour
    colours = {e.id: e.cylinders[0].color for e in scene.entities if e.id.startswith("robot/")}
    stuck = [r for r, c in colours.items() if (c.r, c.g, c.b) == pytest.approx(STUCK_COLOUR)]
    assert stuck == ["robot/obs1"]


def test_record_makes_its_folder_and_refuses_an_unwritable_path(tmp_path):
    done = launch(
        str(LAUNCH / "navlab-1.toml"),
        *FAST,
        "--record",
        str(tmp_path / "new" / "folder" / "run.mcap"),
    )
    assert done.returncode == 0, done.stdout[-2000:]
    assert (tmp_path / "new" / "folder" / "run.mcap").stat().st_size > 1000
    blocker = tmp_path / "file"
    blocker.write_text("")
    refused = launch(str(LAUNCH / "navlab-1.toml"), "--record", str(blocker / "run.mcap"))
    assert refused.returncode == 2 and "cannot write the recording" in refused.stderr
    assert "started" not in refused.stdout


def test_the_lab_loop_closed_rendered_camera_to_wheels_reaches_the_goal(camera_mission):
    """world → rendered frame → camera_gps → pose → DFL → serial link → world (three steps
    of it blind: the next test)."""
    done, _ = camera_mission
    assert done.returncode == 0, done.stdout[-2000:]
    assert "empty floor: 89 obstacle cells found, 0 differ from the map file" in done.stdout
    for robot in ("obs1", "obs2", "obs3", "actor"):  # identity, one robot lit at a time
        assert re.search(rf"camera: {robot} is the robot at \(", done.stdout), robot
    assert "mission reached" in done.stdout
    assert "at the end, every robot stopped" in done.stdout
    # every robot kept its identity for the whole mission: no seen pose nearer another robot
    figures = re.search(
        r"camera: (\d+) frames .*identity: (\d+) poses .*, (\d+) nearer", done.stdout
    )
    assert figures, done.stdout[-2000:]
    frames, checked, mistaken = map(int, figures.groups())
    steps = int(re.search(r"mission reached: (\d+) steps", done.stdout).group(1))
    # a frame every Tc = 0.2 s of a 6 s step, 30 a step; a busy machine drops some (22 a
    # step measured under the whole suite's load): many frames, each one checked
    assert frames > 5 * steps and checked > 3 * frames and mistaken == 0
    # each robot's weakest LED, over the frames it was seen in: clear of the threshold
    margins = re.search(r"LED margin \(response over threshold\): ([^;\n]*)", done.stdout)
    assert margins, done.stdout[-2000:]
    said = dict(re.findall(r"(\w+) ×([\d.]+) \(least", margins.group(1)))
    assert set(said) == {"obs1", "obs2", "obs3", "actor"} and min(map(float, said.values())) > 2
    assert "thin for" not in margins.group(1)


def test_a_camera_that_stops_delivering_frames_holds_the_robots_until_it_returns(camera_mission):
    """No frames for three steps from step 10: every pose goes stale, every agent holds its
    robot, and the mission carries on when frames come back, to the goal."""
    from mcap.reader import make_reader

    done, out = camera_mission
    assert "mission reached" in done.stdout, done.stdout[-2000:]
    assert "robots lost: none" in done.stdout
    assert "the camera delivers no frames: every pose is stale" in done.stdout
    assert re.search(r"frames again after \d+ missed", done.stdout)
    # the robots held while blind: from a sixth of a step after the last frame (five stale
    # control samples) to the next frame, no true pose moved
    truth: dict[str, list[tuple[int, float, float]]] = {}
    gone = back = None
    with out.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages(
            topics=["/log/camera", *(f"/robot/{r}/truth" for r in ROBOTS)]
        ):
            body = json.loads(message.data)
            if channel.topic == "/log/camera":
                gone = message.log_time if "no frames" in body["message"] else gone
                back = message.log_time if "frames again" in body["message"] else back
            else:
                truth.setdefault(body["robot"], []).append((message.log_time, body["x"], body["y"]))
    assert gone and back and back - gone > 2e9  # three steps of a second each
    for robot, poses in truth.items():
        held = [(x, y) for t, x, y in poses if gone + 0.3e9 < t < back]
        assert len(held) > 50, robot
        drift = max(abs(x - held[0][0]) + abs(y - held[0][1]) for x, y in held)
        assert drift < 0.002, (robot, drift)
        travel = abs(poses[-1][1] - poses[0][1]) + abs(poses[-1][2] - poses[0][2])
        assert travel > 0.05, robot  # and it did drive, before and after


def test_twenty_observer_processes_explore_316_by_316_cells_as_the_step_simulator_does(tmp_path):
    """Scale through real processes (issue 18): 20 agents, the coordinator and the world, grid
    motion, on navlab tiled to 316 × 316 cells (`bench scale`'s world); the first 100 steps,
    every robot's cell at every step as the step simulator has it, whose planning keeps its
    state between steps as the coordinator's does."""
    from seeingeye.commands.bench_scale import scale_launch_file

    path = scale_launch_file(tmp_path, 20, 316, 100)
    path.write_text(PATIENT + "speed = 300.0\n" + path.read_text())
    out = tmp_path / "run.json"
    done = launch(str(path), "--json", str(out), timeout=600)
    assert "mission max-steps: 100 steps" in done.stdout, done.stdout[-2000:]
    assert "robots lost: none" in done.stdout
    config = load(path)
    alone = run(
        Scenario(config.truth(), tuple(r.start for r in config.observers), None, None),
        config.policy,
        max_steps=config.max_steps,
    )
    processes = json.loads(out.read_text())
    assert processes["N"] == alone.steps == 100
    assert processes["steps"] == run_json(alone, False)["steps"]  # every robot, every step
