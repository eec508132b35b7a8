"""Experiments on any floor: a team deployed together, checked with networkx's shortest paths
(not our breadth-first walk) on maps we generate."""

from __future__ import annotations

import json
import subprocess
import sys

import networkx as nx
import numpy as np
import pytest
from conftest import ROOT, grid

from base.errors import ScenarioError
from base.mapfile import format_map
from sim.arenas import FAMILIES, generate
from sim.deploy import FAR, team_starts


def graph(truth: np.ndarray) -> nx.Graph:
    g = nx.grid_2d_graph(*truth.shape)
    g.remove_nodes_from([tuple(c) for c in np.argwhere(truth != 0)])
    return g


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_team_stands_together_on_one_region_and_its_goal_lies_far(family, seed):
    truth = generate(family, 500 + seed, (30, 40))
    g = graph(truth)
    team = team_starts(truth, 5, seed, actor=True)
    assert team == team_starts(truth, 5, seed, actor=True)  # reproducible by seed
    cells = [*team.observers, team.actor, team.goal]
    assert len(set(cells)) == len(cells)
    assert all(truth[c] == 0 for c in cells)
    region = nx.node_connected_component(g, team.observers[0])
    assert set(cells) <= region
    # the observers are the cells nearest the drop point by walk: around the first one,
    # nobody outside the team is nearer than the farthest of it (ties aside)
    walk = nx.single_source_shortest_path_length(g, team.observers[0])
    farthest = max(walk[c] for c in team.observers)
    assert all(c in team.observers for c, d in walk.items() if d < farthest)
    assert walk[team.actor] <= farthest + 1
    from_actor = nx.single_source_shortest_path_length(g, team.actor)
    assert from_actor[team.goal] >= FAR * max(from_actor.values())
    # rows of the same size pair on the same starts; a bigger team grows from the same drop
    bigger = team_starts(truth, 8, seed)
    assert bigger.observers[:5] == team.observers and bigger.actor is None


def test_a_region_too_small_for_the_team_is_passed_over_and_none_is_refused():
    truth = grid("#####\n#.#.#\n#.#.#\n#.###\n#####")  # a pocket of 2 and one of 3
    for seed in range(10):
        team = team_starts(truth, 3, seed)
        assert set(team.observers) == {(1, 1), (2, 1), (3, 1)}
    with pytest.raises(ScenarioError, match="no region of the map holds 4 observer"):
        team_starts(truth, 4, 0)
    with pytest.raises(ScenarioError, match="too few"):
        team_starts(truth, 6, 0)


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "seeingeye", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )


def test_experiment_on_another_floor_deploys_teams_and_is_reproducible(tmp_path):
    floor = tmp_path / "strips.txt"
    floor.write_text("\n".join(format_map(generate("strips", 901, (16, 22)))) + "\n")
    outs = []
    for n in (1, 2):
        out = tmp_path / f"run{n}.json"
        done = run("experiment", "exploration", "--map", str(floor), "--trials", "1",
                   "--max-observers", "1", "--jobs", "1", "--json", str(out))  # fmt: skip
        assert done.returncode == 0, done.stderr
        assert "teams deployed from seed 0" in " ".join(done.stdout.split())
        assert "each trial's team deployed together" in done.stdout
        outs.append(json.loads(out.read_text()))
    assert outs[0] == outs[1]
    other = run("experiment", "actor", "--map", str(floor), "--starts", "team", "--seed", "4",
                "--trials", "1", "--max-observers", "1", "--jobs", "1")  # fmt: skip
    assert other.returncode == 0, other.stderr
    assert "teams and goals deployed from seed 4" in " ".join(other.stdout.split())
    paper = run("experiment", "exploration", "--map", str(floor), "--starts", "paper")
    assert paper.returncode == 2 and "use --starts team" in paper.stderr


def test_explore_deploys_the_team_and_the_actor_by_seed():
    args = ("explore", "--map", str(ROOT / "maps" / "office.txt"), "--starts", "team",
            "--seed", "7", "--observers", "4", "--algorithm", "CP", "--actor", "OA")  # fmt: skip
    first, second = run(*args), run(*args)
    assert first.returncode == 0, first.stderr
    assert first.stdout == second.stdout
    assert "actor (OA) ⟨" in first.stdout
    mixed = run(*args, "--goal", "2,2")
    assert mixed.returncode == 2 and "leave out --goal" in mixed.stderr
