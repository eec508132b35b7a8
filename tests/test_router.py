"""Meeting at a Zenoh router: one the launcher starts (TLS on), and one already running."""

from __future__ import annotations

import json
import socket
import subprocess
import sys

from conftest import ROOT, launch, shipped

FAST = ("--world", "grid", "--speed", "300")


def test_the_secure_launch_file_meets_at_its_own_router_over_tls():
    done = launch("launch/navlab-secure.toml", *FAST)
    assert done.returncode == 0, done.stdout[-3000:]
    assert "listening on tls/127.0.0.1:" in done.stdout  # the router, started by the launcher
    assert "mission reached: 38 steps, actor moves (PA) 34" in done.stdout  # navlab.toml's


def test_processes_meet_at_a_router_that_was_already_running(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    router = subprocess.Popen(
        [sys.executable, "-m", "seeingeye.router", "--listen", f"tcp/127.0.0.1:{port}"],
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    try:
        assert "listening on" in router.stdout.readline()
        text = shipped("navlab-paper.toml")
        mission = tmp_path / "mission.toml"
        mission.write_text(text + f'\n[router]\nendpoint = "tcp/127.0.0.1:{port}"\n')
        done = launch(str(mission), *FAST)
        assert done.returncode == 0, done.stdout[-3000:]
        assert f"endpoint tcp/127.0.0.1:{port}" in done.stdout
        assert "started router" not in done.stdout
        assert "mission reached: 85 steps" in done.stdout
    finally:
        router.terminate()
        assert router.wait(10) == 0


def test_the_router_prints_a_zenohd_config_with_the_runs_rules(tmp_path):
    from base.security import Security, make_certs

    make_certs(tmp_path, ["router", "obs1"], days=1)
    Security(tmp_path, "launcher", ["router", "obs1"]).to_json(tmp_path / "security.json")
    security = ["--security", str(tmp_path / "security.json"), "--namespace", "lab"]
    printed = subprocess.run(
        [sys.executable, "-m", "seeingeye", "router", "--print-config", *security],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
    )
    assert printed.returncode == 0, printed.stderr
    config = json.loads(printed.stdout)
    assert config["mode"] == "router"
    assert config["listen"]["endpoints"] == ["tls/0.0.0.0:7447"]
    assert config["transport"]["link"]["tls"]["enable_mtls"] is True
    assert config["access_control"]["default_permission"] == "deny"
    refused = subprocess.run(
        [sys.executable, "-m", "seeingeye", "router", "--security", str(tmp_path / "nope.json")],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
    )
    assert refused.returncode == 2 and "not a security file" in refused.stderr


def test_of_two_routers_one_sigkilled_loses_nothing(tmp_path):
    """The launcher starts two routers, the second linked to the first, and every process
    knows both: when the first dies its clients move to the second within milliseconds, no
    robot is taken as gone and none is lost; the dead router is started again too. (The step
    count may differ from the undisturbed 38 by a step: at 20 ms a step, a report delayed by
    the failover can be judged missing once.)"""
    text = shipped("navlab-secure.toml")
    text = text.replace("[router]", "[router]\ncount = 2\n", 1)
    mission = tmp_path / "two.toml"
    mission.write_text(text + '\n[[fault]]\nat_step = 20\nkill = "router"\n')
    done = launch(str(mission), *FAST)
    assert done.returncode == 0, done.stdout[-3000:]
    assert "started router pid" in done.stdout and "started router2 pid" in done.stdout
    assert "fault: step 20: SIGKILL router " in done.stdout
    assert "restart: the router exited with status -9" in done.stdout
    assert "is gone (liveliness)" not in done.stdout  # nobody was taken for lost
    assert "mission reached" in done.stdout and "robots lost: none" in done.stdout


def test_the_router_table_names_routers_running_or_how_many_to_start(tmp_path):
    import pytest

    from base.errors import InputError
    from base.launchfile import load
    from base.security import role_of, team_names

    text = shipped("navlab-paper.toml")
    cases = {
        "[router]\ncount = 3\n": ("start", 3),
        '[router]\nendpoint = ["tcp/10.0.0.1:7447", "tcp/10.0.0.2:7447"]\n': (
            "tcp/10.0.0.1:7447,tcp/10.0.0.2:7447",
            1,
        ),
        '[router]\nendpoint = "tcp/10.0.0.1:7447"\n': ("tcp/10.0.0.1:7447", 1),
    }
    for table, (router, routers) in cases.items():
        path = tmp_path / "r.toml"
        path.write_text(text + "\n" + table)
        config = load(path)
        assert (config.router, config.routers) == (router, routers), table
    assert team_names(["obs1"], routers=3)[3:6] == ["router", "router2", "router3"]
    assert role_of("router2") == "router" and role_of("routerx") == "agent"
    for table, said in {
        "[router]\ncount = 0\n": "count must be 1 to 4",
        '[router]\ncount = 2\nendpoint = "tcp/10.0.0.1:7447"\n': "may hold endpoint",
        "[router]\nendpoint = []\n": "or a list of such",
        '[router]\nendpoint = ["tcp/a:1,tcp/b:2"]\n': "or a list of such",
    }.items():
        path = tmp_path / "r.toml"
        path.write_text(text + "\n" + table)
        with pytest.raises(InputError, match=said):
            load(path)
    robot = text.replace('id = "obs1"', 'id = "router2"')
    path.write_text(robot)
    with pytest.raises(InputError, match="is the name of a process"):
        load(path)
