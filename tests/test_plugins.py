"""An exploration algorithm is one module and one row (issue 36, item 1): a toy defined here, in
a module of the test's own, runs through the step simulator, a coordinator mission, an auction
mission and `experiment`, named by its place ("module:attribute") or by a row registered for it;
an unknown name is refused in one line by the launch file and the command line. A world kind
is one too (item 2): a toy kind here runs a mission by its place, and the table's rows run."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest
from conftest import FAST, LAUNCH, ROOT, SPEED

from base.launchfile import with_settings
from base.policy import ALGORITHMS, Policy, register_algorithm

TOY = textwrap.dedent(
    '''
    """A toy: every observer heads for the frontier cell nearest it as the crow flies
    (Manhattan), the first in the team's order first; every peer plans alike."""
    from dataclasses import dataclass

    import numpy as np

    from coordinator.algorithm import Observers, PlanAlike
    from coordinator.exploration import observer_moves
    from coordinator.step import observer_graph


    @dataclass(frozen=True)
    class Nearest(PlanAlike):
        stalls: bool = True
        commits: bool = False

        def plan(self, team, frontier, policy, route):
            cells = frontier.cells
            targets = []
            for r, c in team.observers:
                far = np.abs(cells[:, 0] - r) + np.abs(cells[:, 1] - c)
                k = int(np.argmin(far))
                targets.append((int(cells[k, 0]), int(cells[k, 1])))
            others = [team.actor] if team.actor is not None else []
            moves, paths = observer_moves(
                observer_graph(team, frontier), team.observers, targets, others,
                method=policy.method,
            )
            return Observers(targets, moves, paths, frontier.count, team.potential)


    NEAREST = Nearest()
    '''
)


@pytest.fixture
def toy(tmp_path, monkeypatch):
    (tmp_path / "toy_rules.py").write_text(TOY)
    monkeypatch.syspath_prepend(str(tmp_path))
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}
    yield "toy_rules:NEAREST", env
    ALGORITHMS.pop("TOY", None)


def test_a_toy_algorithm_plans_in_the_step_simulator_by_its_place_and_by_its_row(toy):
    from base.mapfile import read_map
    from base.scenario import Scenario
    from sim.stepsim import run

    where, _ = toy
    scenario = Scenario(read_map(ROOT / "maps" / "navlab.txt"), ((3, 2), (5, 2)))
    by_place = run(scenario, Policy(algorithm=where, escape=True), max_steps=2000)
    assert by_place.status == "explored" and by_place.steps > 20
    register_algorithm("TOY", where)
    by_row = run(scenario, Policy(algorithm="TOY", escape=True), max_steps=2000)
    assert (by_row.status, by_row.steps, by_row.positions) == (
        by_place.status,
        by_place.steps,
        by_place.positions,
    )
    cp = run(scenario, Policy(algorithm="CP", escape=True), max_steps=2000)
    assert cp.positions != by_place.positions  # it is its own rule


def launched(text: str, tmp_path, env) -> subprocess.CompletedProcess:
    path = tmp_path / "toy.toml"
    path.write_text(text)
    return subprocess.run(
        [sys.executable, "-m", "seeingeye", "launch", str(path), *FAST],
        capture_output=True, text=True, cwd=ROOT, timeout=240, env=env,
    )  # fmt: skip


@pytest.mark.parametrize("coordination", ["coordinator", "auction"])
def test_a_toy_algorithm_runs_a_mission_through_the_processes(coordination, toy, tmp_path):
    where, env = toy
    text = with_settings(
        LAUNCH / "navlab.toml", algorithm=where, actor="MA", coordination=coordination
    )
    done = launched(text, tmp_path, env)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "mission reached" in done.stdout and "robots lost: none" in done.stdout


def test_a_toy_algorithm_comes_out_of_experiment_with_its_rows(toy, tmp_path):
    where, env = toy
    out = tmp_path / "rows.json"
    done = subprocess.run(
        [sys.executable, "-m", "seeingeye", "experiment", "exploration", "--add", where,
         "--trials", "2", "--max-observers", "1", "--jobs", "1", "--json", str(out)],
        capture_output=True, text=True, cwd=ROOT, timeout=240, env=env,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    rows = {row["algorithm"]: row for row in json.loads(out.read_text())}
    assert where in rows and rows[where]["mean_N"] > 0
    assert {"C", "NC", "EB", "CP"} <= set(rows)


def test_an_unknown_algorithm_is_refused_in_one_line(tmp_path):
    for name, said in (
        ("ZZ", "algorithm must be one of C, NC, EB, CP or a plug-in 'module:attribute'"),
        ("nowhere_at_all:X", "cannot import nowhere_at_all"),
        ("json:NOTHING", "json has no 'NOTHING'"),
    ):
        path = tmp_path / "bad.toml"
        path.write_text(with_settings(LAUNCH / "navlab.toml", algorithm=name))
        done = subprocess.run(
            [sys.executable, "-m", "seeingeye", "launch", str(path)],
            capture_output=True, text=True, cwd=ROOT, timeout=60,
        )  # fmt: skip
        assert done.returncode == 2 and said in done.stderr, done.stderr
        assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
        cli = subprocess.run(
            [sys.executable, "-m", "seeingeye", "explore", "--map", "maps/navlab.txt",
             "--algorithm", name],
            capture_output=True, text=True, cwd=ROOT, timeout=60,
        )  # fmt: skip
        assert cli.returncode == 2 and said in cli.stderr and "Traceback" not in cli.stderr
        with pytest.raises(ValueError, match="algorithm"):
            Policy(algorithm="ZZ")


TOY_WORLD = textwrap.dedent(
    '''
    """A toy world kind: the grid world, but a robot is at its next cell as soon as it is
    told to go (no travel time)."""
    from base.logs import logger
    from base.world_kinds import WorldKind
    from sim.world import GridWorld, grid_loop


    def run(bus, config, links, ended):
        world = GridWorld(config)
        world.travel = 0.0
        logger("world").info("teleporting %d robots", len(world.cells))
        grid_loop(bus, world, config.wall_period, ended)


    TELEPORT = WorldKind("teleport", "robots jump", wheels=False, runs="toy_world:run")
    '''
)


def test_a_toy_world_kind_runs_a_mission_by_its_place(tmp_path):
    (tmp_path / "toy_world.py").write_text(TOY_WORLD)
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}
    text = with_settings(LAUNCH / "navlab.toml", world="toy_world:TELEPORT", actor="MA")
    path = tmp_path / "toy.toml"
    path.write_text(text)
    done = subprocess.run(
        [sys.executable, "-m", "seeingeye", "launch", str(path), "--speed", SPEED],
        capture_output=True, text=True, cwd=ROOT, timeout=240, env=env,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "mission reached" in done.stdout and "robots lost: none" in done.stdout
    assert "world: teleporting 4 robots" in done.stdout


def test_every_world_kind_of_the_table_runs_and_an_unknown_one_is_refused(tmp_path):
    from base.world_kinds import WORLDS
    from sim.world import load_world

    assert {"physics", "grid"} <= set(WORLDS)
    for name in WORLDS:
        assert callable(load_world(name)), name
    for name, said in (
        ("ZZ", "world must be one of physics, grid or a plug-in 'module:attribute'"),
        ("nowhere_at_all:X", "cannot import nowhere_at_all"),
        ("json:dumps", "world 'json:dumps' is a function, not a base.world_kinds.WorldKind"),
    ):
        path = tmp_path / "bad.toml"
        path.write_text(with_settings(LAUNCH / "navlab.toml", world=name))
        for argv in ([str(path)], [str(LAUNCH / "navlab.toml"), "--world", name]):
            done = subprocess.run(
                [sys.executable, "-m", "seeingeye", "launch", *argv],
                capture_output=True, text=True, cwd=ROOT, timeout=60,
            )  # fmt: skip
            assert done.returncode == 2 and said in done.stderr, done.stderr
            assert "Traceback" not in done.stderr
