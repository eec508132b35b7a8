"""The referee's rules on their own, over a stand-in for the bus: a camera that is down holds
the step; a lost robot's report of the very step judged is its cue to rejoin (auction peers)."""

import threading
import time
from types import SimpleNamespace

from conftest import LAUNCH

from base.launchfile import load
from base.messages import Report
from coordinator.referee import GONE_AFTER, Referee, Reports

CONFIG = load(LAUNCH / "navlab-camera.toml")
BUS = SimpleNamespace(subscribe=lambda *_: None, is_alive=lambda *_: False)


def referee(**rules) -> tuple[Referee, Reports]:
    reports = Reports(CONFIG.truth().shape)
    for robot in ("camera", "obs1", "obs2", "obs3", "actor"):
        reports.on_alive(robot, True)
    cells = {r.id: r.start for r in CONFIG.robots}
    return Referee(BUS, CONFIG, reports, cells, **rules), reports


def test_a_camera_that_is_down_holds_the_next_step_until_it_is_back_and_costs_no_robot():
    judge, reports = referee()
    reports.on_alive("camera", False)
    time.sleep(GONE_AFTER + 0.2)  # gone: no longer a flicker
    back = threading.Timer(0.5, reports.on_alive, ("camera", True))
    back.start()
    started = time.monotonic()
    judge.await_camera(7)
    held = time.monotonic() - started
    back.join()
    assert 0.4 < held < 5.0  # until the token came back, not the 30 s bound
    # the step after: every robot that did not get there (its poses stale) is not held to it
    commands = {r.id: (r.start[0] + 1, r.start[1]) for r in CONFIG.robots}
    got = {r: Report(r, 7, judge.cells[r], False, []) for r in commands}
    judge.camera_losses -= 1  # as if the camera went while the step's robots were moving
    judge.judge(7, commands, got)
    assert all(n == 0 for n in judge.not_reached.values()), judge.not_reached


def test_a_camera_that_is_up_holds_nothing():
    judge, _ = referee()
    started = time.monotonic()
    judge.await_camera(3)
    assert time.monotonic() - started < 0.1


def test_on_cue_a_lost_robot_rejoins_after_the_step_its_report_names_and_not_before():
    judge, reports = referee(rejoin=True, on_cue=True)
    judge.lost = {"obs2"}
    commands = {"obs1": (4, 4), "obs3": (8, 4), "actor": (2, 3)}
    reports.on_report("", Report("obs2", 32, (6, 4), True, []))  # its cue: back after step 32
    for step in (30, 31):
        outcome = judge.judge(
            step, commands, {r: Report(r, step, c, True, []) for r, c in commands.items()}
        )
        assert outcome.rejoined == [] and "obs2" in judge.lost, step
    outcome = judge.judge(
        32, commands, {r: Report(r, 32, c, True, []) for r, c in commands.items()}
    )
    assert outcome.rejoined == ["obs2"] and outcome.cells["obs2"] == (6, 4)
    assert "obs2" not in judge.lost


def test_on_cue_a_gone_robot_does_not_rejoin_even_with_its_cue():
    judge, reports = referee(rejoin=True, on_cue=True)
    judge.lost = {"obs2"}
    reports.on_report("", Report("obs2", 12, (6, 4), True, []))
    reports.on_alive("obs2", False)
    time.sleep(GONE_AFTER + 0.2)
    outcome = judge.judge(12, {"obs1": (4, 4)}, {"obs1": Report("obs1", 12, (4, 4), True, [])})
    assert outcome.rejoined == [] and "obs2" in judge.lost


def test_a_long_mission_keeps_the_reports_of_its_last_steps_only():
    """Kept for the whole mission, every report made each full garbage collection slower (a
    coordinator of 20 robots on 10⁵ cells: eight collections of 20 to 650 ms)."""
    reports = Reports(CONFIG.truth().shape)
    robots = ["obs1", "obs2", "obs3"]
    sizes = []
    for step in range(2000):
        for robot in robots:
            reports.on_report("", Report(robot, step, (1, 1), True, [(1, 2, 0), (2, 2, 1)]))
        got = reports.wait(step, robots, 1.0)
        assert sorted(got) == robots and all(r.step == step for r in got.values())
        assert all((step - 1, r) in reports.arrived for r in robots) or step == 0  # latency
        sizes.append(len(reports.by_step) + len(reports.arrived))
    assert max(sizes[100:]) == sizes[100] <= 4 * (len(robots) + 1)


def test_a_served_state_stays_the_state_it_was_while_the_next_step_is_judged():
    """A peer keeps its state before each step and serves it to a peer that rejoins when
    asked, later: judging the next step meanwhile must not change what it serves."""
    import json

    from coordinator.mission import Outcome, Progress

    judge, reports = referee(rejoin=True, on_cue=True)
    cells = dict(judge.cells)
    observers = [o.id for o in CONFIG.observers]
    progress = Progress.first(reports.shape, Outcome(dict(cells), []), observers)
    saved = {"progress": progress.to_json(), "referee": judge.to_json()}
    then = json.dumps(saved)
    got = {r: Report(r, 1, c, True, []) for r, c in cells.items() if r != "obs2"}  # obs2: a miss
    progress.carried_out(judge.judge(1, cells, got), cells, observers, "actor")
    assert judge.misses["obs2"] == 1 and len(progress.eta) == 2  # the live state moved on
    assert json.dumps(saved) == then  # what is served did not


def test_a_restored_referee_frees_what_a_lost_robot_touched_as_the_live_one_does():
    """Each lost robot's touched cells go with the referee's state: when the robot returns,
    a peer restored from that state frees the same cells as the peer it came from."""
    from base.messages import Pose

    live, _ = referee(rejoin=True, on_cue=True)
    live.lost = {"obs2"}
    live.wrecks.watch("obs2")
    for x in (0.35, 0.65):  # its agent dead, its e-puck drives on through two cells
        live.wrecks.on_pose("", Pose("obs2", x, 0.35, 0.0, 0.0))
    restored, _ = referee(rejoin=True, on_cue=True)
    restored.restore(live.to_json())
    freed = live.wrecks.release("obs2")
    assert len(freed) == 2 and restored.wrecks.release("obs2") == freed


def test_a_stray_report_of_a_step_far_ahead_stops_no_robot_from_rejoining():
    """One decodable report of a step no robot can be at: it does not stand for the robot's
    newest report (where a returning robot rejoins), nor hide its real cue."""
    judge, reports = referee(rejoin=True, on_cue=True)
    judge.lost = {"obs2"}
    reports.wait(31, [], 0.0)  # the loop is at step 31
    reports.on_report("", Report("obs2", 10**12, (1, 1), True, []))
    reports.on_report("", Report("obs2", 32, (6, 4), True, []))  # its real cue
    assert reports.latest["obs2"].step == 32
    commands = {"obs1": (4, 4), "obs3": (8, 4), "actor": (2, 3)}
    got = {r: Report(r, 32, c, True, []) for r, c in commands.items()}
    outcome = judge.judge(32, commands, got)
    assert outcome.rejoined == ["obs2"] and outcome.cells["obs2"] == (6, 4)
    # coordinator mode: a robot back after a loss rejoins where it last reported
    judge, reports = referee()
    reports.wait(31, [], 0.0)
    reports.on_report("", Report("obs2", 31, (6, 4), True, []))
    reports.on_report("", Report("obs2", 10**12, (1, 1), True, []))
    assert reports.latest["obs2"].cell == (6, 4)
