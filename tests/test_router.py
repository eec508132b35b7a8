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
    assert "mission reached: 85 steps" in done.stdout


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
        text = shipped("navlab.toml")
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
