"""The command line as a user meets it: outputs, JSON files, and one-line errors with status 2."""

import json
import subprocess
import sys

import pytest
from conftest import MAPS, ROOT

from seeingeye.cli import main

NAVLAB = str(MAPS / "navlab.txt")


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "seeingeye", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )


def test_explore_writes_the_run_as_json(tmp_path):
    out = tmp_path / "run.json"
    done = run_cli(
        "explore",
        "--map",
        NAVLAB,
        "--observers",
        "3",
        "--algorithm",
        "C",
        "--actor",
        "MA",
        "--goal",
        "9,15",
        "--actor-start",
        "2,2",
        "--json",
        str(out),
    )
    assert done.returncode == 0, done.stderr
    assert "reached after" in done.stdout and "NA = " in done.stdout
    data = json.loads(out.read_text())
    assert data["status"] == "reached"
    assert data["NA"] == data["N"] == len(data["steps"]) - 1
    assert len(data["eta"]) == len(data["gamma"]) == data["N"] + 1
    assert data["steps"][0]["robots"] == {
        "obs1": [4, 2],
        "obs2": [6, 2],
        "obs3": [8, 2],
        "actor": [2, 2],
    }
    assert data["steps"][-1]["robots"]["actor"] == [9, 15]
    assert isinstance(data["PA"], int) and data["PA"] >= 26
    assert len(data["known"]) == 20 and all(len(line) == 27 for line in data["known"])


def test_plan_draws_the_path_and_prints_its_cost(capsys):
    code = main(["plan", "--map", NAVLAB, "--from", "2,2", "--to", "9,15", "--role", "actor"])
    out = capsys.readouterr().out
    assert code == 0
    assert "26 moves, cost 26" in out
    assert out.count("*") == 25 and "S" in out and "G" in out


def test_plan_json_agrees_across_methods(capsys):
    costs = set()
    for method in ("scan", "bidir-heap", "csgraph"):
        main(
            [
                "plan",
                "--map",
                NAVLAB,
                "--from",
                "2,2",
                "--to",
                "20,27",
                "--method",
                method,
                "--json",
            ]
        )
        data = json.loads(capsys.readouterr().out)
        costs.add(data["cost"])
        assert data["cells"][0] == [2, 2] and data["cells"][-1] == [20, 27]
    assert len(costs) == 1


def test_experiment_rows_as_json(tmp_path, capsys):
    out = tmp_path / "rows.json"
    code = main(
        [
            "experiment",
            "exploration",
            "--trials",
            "2",
            "--max-observers",
            "1",
            "--jobs",
            "1",
            "--json",
            str(out),
        ]
    )
    assert code == 0
    rows = json.loads(out.read_text())
    assert [(r["observers"], r["algorithm"], r["alpha"]) for r in rows] == [
        (1, "C", a) for a in (1.0, 10.0, 20.0, 30.0, 40.0, 50.0)
    ] + [(1, "NC", None), (1, "EB", None), (1, "CP", None)]
    for row in rows:
        assert {"mean_N", "std_N", "mean_eta50"} <= row.keys()
        assert row["trials"] == 2
    assert "paper" in capsys.readouterr().out


def test_actor_experiment_as_json(tmp_path):
    out = tmp_path / "actor.json"
    assert (
        main(
            [
                "experiment",
                "actor",
                "--trials",
                "2",
                "--max-observers",
                "2",
                "--jobs",
                "2",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    rows = json.loads(out.read_text())
    assert [(r["observers"], r["algorithm"], r["actor"]) for r in rows] == [
        (n, alg, actor) for n in (1, 2) for alg, actor in (("C", "NMA"), ("C", "MA"), ("CP", "OA"))
    ]
    assert all(r["mean_NA"] > 0 and r["unfinished"] == 0 for r in rows)


def test_experiment_plots(tmp_path):
    assert (
        main(
            [
                "experiment",
                "exploration",
                "--trials",
                "1",
                "--max-observers",
                "3",
                "--plot",
                str(tmp_path),
            ]
        )
        == 0
    )
    for name in ("eta.png", "gamma.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def write(tmp_path, text):
    path = tmp_path / "map.txt"
    path.write_text(text)
    return str(path)


BAD = [
    ("ragged", "...\n..\n", ["explore"], ":2: row has 2 columns"),
    ("empty", "", ["explore"], "the map is empty"),
    ("unknown character", "..\n.x\n", ["explore"], ":2: column 2: unknown character 'x'"),
    ("start on an obstacle", "...\n.#.\n", ["explore", "--starts", "2,2"], "is an obstacle"),
    ("start outside", "...\n", ["explore", "--starts", "5,1"], "outside the 1 × 3 map"),
    ("two on one cell", "...\n", ["explore", "--starts", "1,1;1,1"], "both start on ⟨1, 1⟩"),
    (
        "too many observers",
        ".#\n",
        ["explore", "--starts", "1,1;1,1;1,1"],
        "3 robots but only 1 free cell",
    ),
    (
        "goal outside",
        "...\n...\n",
        ["explore", "--starts", "1,1", "--actor", "MA", "--goal", "9,9", "--actor-start", "2,1"],
        "the goal ⟨9, 9⟩ is outside the 2 × 3 map",
    ),
    (
        "actor without goal",
        "...\n",
        ["explore", "--starts", "1,1", "--actor", "MA"],
        "--actor needs --goal",
    ),
    ("bad cell label", "...\n", ["explore", "--starts", "1;2"], "expected K,J"),
    (
        "plan to an obstacle",
        "..#\n",
        ["plan", "--from", "1,1", "--to", "1,3"],
        "is not an explored free cell",
    ),
]


@pytest.mark.parametrize(("case", "text", "args", "message"), BAD, ids=[b[0] for b in BAD])
def test_user_mistakes_are_one_line_and_status_2(case, text, args, message, tmp_path, capsys):
    path = write(tmp_path, text)
    code = main([args[0], "--map", path, *args[1:]])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("seeingeye: error: ")
    assert message in err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["explore", "--map", NAVLAB, "--alpha", "-1"], "'-1': expected from 0"),
        (["explore", "--map", NAVLAB, "--alpha", "nan"], "'nan': expected from 0"),
        (["explore", "--map", NAVLAB, "--alpha", "inf"], "'inf': expected from 0"),
        (["explore", "--map", NAVLAB, "--algorithm", "EB", "--penalty", "-2"], "expected"),
        (["explore", "--map", NAVLAB, "--observers", "0"], "'0': expected from 1"),
        (["explore", "--map", NAVLAB, "--max-steps", "x"], "'x' is not a number"),
        (["experiment", "exploration", "--jobs", "-1"], "'-1': expected from 0"),
        (["experiment", "exploration", "--trials", "21"], "'21': expected from 1 to 20"),
        (["experiment", "exploration", "--max-steps", "-5"], "'-5': expected from 1"),
    ],
)
def test_bad_numbers_are_refused_before_any_work(args, message, capsys):
    with pytest.raises(SystemExit) as stop:
        main(args)
    assert stop.value.code == 2
    assert message in capsys.readouterr().err


def test_plot_needs_the_exploration_rows_and_says_so_before_running(tmp_path, capsys):
    assert main(["experiment", "actor", "--plot", str(tmp_path)]) == 2
    assert main(["experiment", "exploration", "--max-observers", "2", "--plot", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "use it with 'exploration'" in err and "--max-observers 3" in err


def test_observers_and_starts_must_agree(capsys):
    assert main(["explore", "--map", NAVLAB, "--observers", "3", "--starts", "4,2"]) == 2
    assert "--observers 3 but --starts gives 1 cells" in capsys.readouterr().err


def test_a_real_process_prints_no_traceback_for_a_missing_map(tmp_path):
    done = run_cli("explore", "--map", str(tmp_path / "missing.txt"))
    assert done.returncode == 2
    assert done.stderr.strip().endswith("cannot read: No such file or directory")
    assert "Traceback" not in done.stderr and done.stderr.count("\n") == 1


def test_version_names_the_package_version():
    from importlib.metadata import version

    done = subprocess.run(
        [sys.executable, "-m", "seeingeye", "--version"], capture_output=True, text=True, cwd=ROOT
    )
    assert done.returncode == 0 and done.stdout.startswith(f"seeingeye {version('seeingeye')}")


def test_every_launch_file_setting_is_checked_and_its_default_is_the_configs(tmp_path):
    """A new LaunchConfig or Policy field is a launch-file key at once: it must get a check
    (a wrong type is one clear line) and its default comes from the dataclass."""
    from base.errors import InputError
    from base.launchfile import _SETTINGS, LaunchConfig, _typed, load
    from base.policy import LAUNCHED

    for key in sorted(_SETTINGS):
        with pytest.raises(InputError, match=key):
            _typed("f.toml", {key: {"not": "a value"}})
    plain = tmp_path / "plain.toml"
    robot = '[[robot]]\nid = "obs1"\nrole = "observer"\nstart = [4, 3]\n'
    plain.write_text(f'map = "{MAPS / "navlab.txt"}"\n{robot}')
    config = load(plain)
    assert config.policy == LAUNCHED and config.policy.escape  # launched missions escape cycles
    assert config.step_time == LaunchConfig.__dataclass_fields__["step_time"].default


def test_every_command_and_verb_the_parser_takes_has_something_that_runs_it():
    import argparse
    import importlib

    from seeingeye.cli import _RUNS, _parser

    (sub,) = [a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction)]
    by_verb = {key[0] for key in _RUNS if isinstance(key, tuple)}  # record, bench
    wanted = set()
    for name, parser in sub.choices.items():
        (which,) = [a for a in parser._actions if a.dest == "which"] or [None]
        if which is None or name not in by_verb:
            wanted.add(name)
        else:
            wanted |= {(name, verb) for verb in which.choices}
    assert wanted == set(_RUNS)
    for target in _RUNS.values():
        module, function = target.split(":")
        assert callable(getattr(importlib.import_module(module), function)), target


def test_bench_arenas_sets_cp_and_oa_beside_the_papers_best_on_generated_arenas(tmp_path):
    out = tmp_path / "arenas.json"
    args = ["bench", "arenas", "--arenas", "1", "--trials", "1", "--max-observers", "1"]
    assert main([*args, "--seed", "1000", "--jobs", "2", "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    assert sorted(figures["per_map"]) == ["navlab", "rooms 1000", "scatter 1000", "strips 1000"]
    one = figures["summary"]["1"]
    assert one["cp_unfinished"] == 0  # CP never stalls
    for name, by_team in figures["per_map"].items():
        ratio = by_team["1"]["exploration"]
        assert ratio is not None and 0.3 < ratio < 3, name


def test_experiments_run_on_any_arena_whose_protocol_cells_are_free(tmp_path, capsys):
    from base.mapfile import format_map
    from sim.arenas import generate

    truth = generate("rooms", 5)
    fine = tmp_path / "rooms-5.txt"
    fine.write_text("\n".join(format_map(truth)) + "\n")
    out = tmp_path / "rows.json"
    args = ["--trials", "1", "--max-observers", "1", "--jobs", "1", "--json", str(out)]
    assert main(["experiment", "actor", "--map", str(fine), *args]) == 0
    rows = json.loads(out.read_text())
    assert [(r["algorithm"], r["actor"]) for r in rows] == [("C", "NMA"), ("C", "MA"), ("CP", "OA")]
    assert all(r["NA_over_LB"] >= 1 for r in rows)  # the bound is a bound
    assert set(rows[2]["paired"]) == {"MA", "NMA"}
    truth[3, 1] = 1  # ⟨4, 2⟩: the first observer's start in both protocols
    bad = tmp_path / "blocked.txt"
    bad.write_text("\n".join(format_map(truth)) + "\n")
    capsys.readouterr()
    assert main(["experiment", "exploration", "--map", str(bad), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "observer 1's start ⟨4, 2⟩ is an obstacle" in err


def test_bench_scale_measures_the_map_on_the_bus_growing_with_what_was_seen(tmp_path, capsys):
    out = tmp_path / "scale.json"
    args = ["bench", "scale", "--robots", "3", "--sides", "100", "--steps", "25", "--whole", "40"]
    assert main([*args, "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    (sim,) = figures["simulator"]
    assert sim["steps"] == 25 and sim["whole_bytes"] > 10_000  # 10⁴ cells, a byte each
    # a whole mission; below INCREMENTAL_CELLS no loop keeps a state: one row, from scratch
    (mission,) = figures["missions"]
    assert mission["planning"] == "scratch" and mission["status"] == "explored"
    assert mission["steps"] > 20 and mission["step_ms"] <= mission["step_p99_ms"]
    assert {p["mode"] for p in figures["processes"]} == {"coordinator", "auction"}
    for run in figures["processes"]:
        # as travelled, read back from the recording: two keyframes in 25 steps, deltas between
        assert run["steps"] == 25, run
        assert 0 < run["map_bytes"] < sim["whole_bytes"] / 3, run
        assert 0 < run["latency_ms"] <= run["latency_p99_ms"], run
    capsys.readouterr()
    assert main(["bench", "scale", "--sides", "4"]) == 2
    assert "no room to explore" in capsys.readouterr().err
    assert main(["bench", "scale", "--robots", "3,x"]) == 2


def test_every_benchmark_refuses_another_ones_option(capsys):
    from seeingeye.cli import BENCH_OPTIONS

    every = set().union(*BENCH_OPTIONS.values())
    values = {"against": "HEAD", "arenas": "2", "cell": "0.2", "jobs": "1", "json": "x.json",
              "kills": "2", "maps": "d", "max_observers": "2", "max_steps": "9", "mode": "auction",
              "only": "simulator", "plots": "d", "quick": None, "robots": "3", "seed": "2",
              "sides": "32", "speed": "9", "steps": "3", "trials": "2", "whole": "40"}  # fmt: skip
    assert set(values) == every
    for bench, takes in BENCH_OPTIONS.items():
        for option in sorted(every - takes):
            flag = ["--" + option.replace("_", "-")]
            flag += [] if values[option] is None else [values[option]]
            assert main(["bench", bench, *flag]) == 2
            err = capsys.readouterr().err
            assert err.startswith(f"seeingeye: error: bench {bench} takes no {flag[0]}"), err
