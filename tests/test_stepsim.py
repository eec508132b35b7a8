import re

import numpy as np
import pytest
from conftest import MAPS, ROOT, grid

from base.errors import ScenarioError
from base.mapfile import read_map
from base.policy import Policy
from base.scenario import Scenario
from sim.stepsim import EXPLORED, MAX_STEPS, REACHED, STALLED, UNREACHABLE, run


def test_one_observer_explores_a_corridor_one_cell_a_step():
    truth = grid("......")
    result = run(Scenario(truth, ((0, 0),)), Policy(algorithm="C"))
    assert result.status == EXPLORED
    assert result.steps == 4  # from ⟨1, 1⟩ it must stand on ⟨1, 5⟩ to see ⟨1, 6⟩
    assert [p["obs1"] for p in result.positions] == [(0, c) for c in range(5)]
    assert result.eta == pytest.approx([100 * k / 6 for k in (2, 3, 4, 5, 6)])
    assert result.gamma[:2] == [0.0, 0.0]
    assert result.gamma[2:] == pytest.approx([100 * (1 - 1 / 3)] * 3)
    assert (result.known == truth).all()


@pytest.mark.parametrize("algorithm", ["C", "NC", "EB"])
def test_every_algorithm_explores_navlab(navlab, algorithm):
    result = run(Scenario(navlab, ((3, 1), (5, 1), (7, 1))), Policy(algorithm=algorithm))
    assert result.status == EXPLORED
    assert result.eta[-1] == 100.0
    assert all(a <= b for a, b in zip(result.eta, result.eta[1:], strict=False))


@pytest.mark.parametrize("actor", ["MA", "NMA"])
def test_the_actor_reaches_the_goal_on_navlab(navlab, actor):
    scenario = Scenario(navlab, ((3, 2), (5, 2), (7, 2)), actor=(1, 1), goal=(8, 14))
    result = run(scenario, Policy(actor=actor))
    assert result.status == REACHED
    assert result.positions[-1]["actor"] == (8, 14)
    moves = sum(
        a["actor"] != b["actor"]
        for a, b in zip(result.positions, result.positions[1:], strict=False)
    )
    assert result.actor_moves == moves >= 26  # 26 is the shortest route, ⟨2, 2⟩ → ⟨9, 15⟩


def test_an_observer_parked_on_the_only_route_blocks_the_paper_but_gives_way_here():
    truth = grid("""
        .......
        #####.#
    """)
    scenario = Scenario(truth, ((0, 3),), actor=(0, 0), goal=(0, 6))
    paper = run(scenario, Policy(give_way=False))
    ours = run(scenario, Policy(give_way=True))
    # the observer finishes exploring on ⟨1, 6⟩, the last cell before the goal
    assert paper.status == STALLED and paper.positions[-1]["obs1"] == (0, 5)
    assert ours.status == REACHED
    assert (1, 5) in [p["obs1"] for p in ours.positions]  # it stepped into the side pocket


def test_an_enclosed_goal_ends_the_run_as_unreachable():
    truth = grid("""
        ........
        ........
        ..####..
        ..#..#..
        ..####..
        ........
    """)
    result = run(Scenario(truth, ((0, 0),), actor=(5, 7), goal=(3, 3)), Policy())
    assert result.status == UNREACHABLE
    assert result.eta[-1] < 100  # the goal cell itself is never seen


def test_an_unseen_goal_still_draws_observers_to_see_it(navlab):
    # ⟨20, 17⟩'s only unknown neighbour late in the run is the goal itself
    scenario = Scenario(navlab, ((3, 1), (5, 1), (7, 1)), actor=(1, 1), goal=(19, 16))
    result = run(scenario, Policy())
    assert result.status == REACHED


def test_a_run_that_finishes_on_the_last_allowed_step_is_finished():
    truth = grid("......")
    assert run(Scenario(truth, ((0, 0),)), Policy(), max_steps=4).status == EXPLORED
    assert run(Scenario(truth, ((0, 0),)), Policy(), max_steps=3).status == MAX_STEPS
    open_ = grid("...")
    reached = run(Scenario(open_, ((0, 0),), actor=(0, 1), goal=(0, 2)), Policy(), max_steps=1)
    assert reached.status == REACHED and reached.steps == 1


def test_the_step_guard_ends_a_run():
    truth = grid("." * 30)
    result = run(Scenario(truth, ((0, 0),)), Policy(algorithm="EB"), max_steps=3)
    assert result.status == MAX_STEPS and result.steps == 3 and len(result.eta) == 4


@pytest.mark.parametrize(
    ("scenario", "message"),
    [
        (Scenario(grid(".#."), ((0, 1),)), "observer 1's start ⟨1, 2⟩ is an obstacle"),
        (Scenario(grid("..."), ((0, 5),)), "observer 1's start ⟨1, 6⟩ is outside the 1 × 3 map"),
        (Scenario(grid("..."), ((0, 0), (0, 0))), "observer 2 and observer 1 both start on"),
        (Scenario(grid(".#."), ((0, 0), (0, 2), (0, 1))), "3 robots but only 2 free cells"),
        (Scenario(grid("..."), ((0, 0),), (0, 1), (3, 3)), "the goal ⟨4, 4⟩ is outside"),
        (Scenario(grid("..."), ((0, 0),), (0, 1), (0, 0)), "observer 1 starts on the goal"),
        (Scenario(grid("..."), ((0, 0),), (0, 1), None), "give both or neither"),
        (Scenario(grid("..?"), ((0, 0),)), "unknown '?' cells"),
        (Scenario(grid("..."), ()), "at least one observer"),
    ],
)
def test_scenarios_that_cannot_run_say_why(scenario, message):
    with pytest.raises(ScenarioError, match=re.escape(message)):
        scenario.check()


def test_runs_are_deterministic(navlab):
    scenario = Scenario(navlab, ((4, 1), (6, 1)), actor=(2, 1), goal=(8, 14))
    a, b = run(scenario, Policy()), run(scenario, Policy())
    assert a.positions == b.positions and a.steps == b.steps
    assert np.array_equal(a.known, b.known)


def test_a_failed_move_is_not_taken_for_a_cycle_of_the_plan():
    """With real motion a move can fail (a late pose, a bump); the state comes back with
    nothing new seen, and the mission must go on, not end as stalled."""
    from base.grid import sv_states
    from coordinator.mission import Outcome, run_mission

    truth = grid("......")

    def execute(step, commands, plan):
        cells = dict(commands)
        if step == 2:
            cells["obs1"] = (0, 1)  # the second move fails: the robot stays where it was
        return Outcome(cells, [s for c in cells.values() for s in sv_states(truth, c)])

    start = Outcome({"obs1": (0, 0)}, sv_states(truth, (0, 0)))
    result = run_mission(truth.shape, start, ["obs1"], Policy(), execute)
    assert result.status == EXPLORED
    assert result.positions[2]["obs1"] == result.positions[1]["obs1"] == (0, 1)


@pytest.mark.parametrize("algorithm, actor", [("C", "MA"), ("EB", "MA"), ("CP", "OA")])
def test_a_mission_stopped_at_any_step_goes_on_from_its_checkpoint_to_the_same_end(
    algorithm, actor
):
    """A restarted coordinator's way back: the loop's state written as JSON before a step,
    read back into a new loop, and the run ends exactly as it would have."""
    import json

    from base.grid import sv_states
    from base.mapfile import read_map
    from coordinator.mission import Outcome, Progress, run_mission

    truth = read_map(ROOT / "maps" / "navlab.txt")
    starts = {"obs1": (3, 2), "obs2": (5, 2), "obs3": (7, 2), "actor": (1, 1)}
    policy = Policy(algorithm, 30.0, actor=actor)

    def execute(_step, commands, _plan):
        seen = [s for r, c in commands.items() if r != "actor" for s in sv_states(truth, c)]
        return Outcome(dict(commands), seen)

    def mission(**kw):
        first = Outcome(dict(starts), [s for c in starts.values() for s in sv_states(truth, c)])
        return run_mission(
            truth.shape,
            first,
            ["obs1", "obs2", "obs3"],
            policy,
            execute,
            actor="actor",
            goal=(8, 14),
            max_steps=300,
            **kw,
        )

    whole = mission()
    saved = {}

    def keep(progress):
        saved[progress.step] = json.dumps(progress.to_json())

    mission(checkpoint=keep)
    for step in (0, 1, whole.steps // 2, whole.steps - 1):
        again = mission(resume=Progress.from_json(json.loads(saved[step])))
        assert (again.status, again.steps, again.actor_moves) == (
            whole.status,
            whole.steps,
            whole.actor_moves,
        )
        assert again.positions == whole.positions and again.eta == whole.eta
        assert (again.known == whole.known).all()


def test_escape_takes_a_lone_observer_out_of_cs_cycle_and_the_run_goes_on():
    """C with one observer cycles on navlab from some starts (its V ignores walls): the
    paper's rule ends the run `stalled`; with `escape`, EB's potentials move it until a new
    cell is seen, and the run explores the whole map. Runs that never cycle are unchanged."""
    from sim.experiments import exploration_starts

    navlab = read_map(MAPS / "navlab.txt")
    stalled = unchanged = 0
    for starts in exploration_starts(1):
        paper = run(Scenario(navlab, starts), Policy("C", 30.0), max_steps=2000)
        ours = run(Scenario(navlab, starts), Policy("C", 30.0, escape=True), max_steps=2000)
        if paper.status == STALLED:
            stalled += 1
            assert ours.status == EXPLORED, starts
            assert ours.steps > paper.steps
            assert ours.positions[: paper.steps + 1] == paper.positions  # the same until then
        else:
            unchanged += 1
            assert (ours.status, ours.positions) == (paper.status, paper.positions)
    assert stalled and unchanged  # the protocol's starts hold both kinds


@pytest.mark.parametrize(
    ("cut", "comes_back", "status"),
    [
        (["actor"], True, REACHED),
        (["actor"], False, "actor-lost"),
        (["obs1", "obs2", "obs3"], True, REACHED),
        (["obs1", "obs2", "obs3"], False, "no-observers"),
    ],
)
def test_a_mission_with_the_actor_or_every_observer_cut_off_waits_for_them_uncounted(
    cut, comes_back, status
):
    """A cut link takes the actor (or the whole team) at step 6: the loop asks for them back
    before it ends, commands nobody meanwhile, and goes on where they are when they return."""
    from base.grid import sv_states
    from coordinator.mission import Outcome, run_mission

    truth = read_map(ROOT / "maps" / "navlab.txt")
    starts = {"obs1": (3, 2), "obs2": (5, 2), "obs3": (7, 2), "actor": (1, 1)}
    where = dict(starts)
    steps, waits = [], []

    def execute(step, commands, _plan):
        steps.append(step)
        moved = {r: c for r, c in commands.items() if not (step == 6 and r in cut)}
        where.update(moved)
        seen = [s for r, c in moved.items() if r != "actor" for s in sv_states(truth, c)]
        return Outcome(moved, seen, lost=cut if step == 6 else [])

    def await_return(step, needed):
        assert needed == (["actor"] if cut == ["actor"] else ["obs1", "obs2", "obs3"])
        waits.append(step)
        if not comes_back or len(waits) > 1:
            return Outcome({}, [])
        return Outcome({r: where[r] for r in cut}, [], rejoined=list(cut))

    first = Outcome(dict(starts), [s for c in starts.values() for s in sv_states(truth, c)])
    run = run_mission(
        truth.shape,
        first,
        ["obs1", "obs2", "obs3"],
        Policy("C", 30.0),
        execute,
        actor="actor",
        goal=(8, 14),
        max_steps=300,
        await_return=await_return,
    )
    assert run.status == status
    assert waits[0] == 6 and steps == list(range(1, run.steps + 1))  # no step while waiting
    if comes_back:
        assert waits == [6] and run.lost == [] and run.positions[-1]["actor"] == (8, 14)
    else:
        assert waits == [6] and run.steps == 6 and sorted(run.lost) == sorted(cut)
