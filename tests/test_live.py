"""A mission watched live: `launch --live` serves the recorder's channels to the Foxglove app
while the mission runs."""

import json
import socket
import threading

from conftest import launch
from foxglove_ws import FoxgloveClient
from test_processes import FAST, LAUNCH, start

from seeingeye.commands.launch import free_port


def test_a_mission_launched_live_is_on_the_foxglove_websocket_while_it_runs():
    port = free_port()
    proc = start(str(LAUNCH / "navlab-1.toml"), *FAST, "--live", "--live-port", str(port))
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    client = None
    try:
        client = FoxgloveClient(port, timeout=30)
        assert client.handshake.startswith("HTTP/1.1 101"), client.handshake
        client.until_advertised({"/mission", "/views/robots", "/views/map"}, timeout=60)
        client.subscribe("/mission")
        states = [json.loads(m) for _, m in client.messages(1, 5, timeout=60)]
        proc.wait(timeout=120)
        reader.join(timeout=5)
    finally:
        proc.kill()
        if client is not None:
            client.close()
    out = "".join(lines)
    assert proc.returncode == 0, out[-2000:]
    assert f"live: Foxglove WebSocket on ws://127.0.0.1:{port}" in out
    assert "mission reached" in out
    steps = [s["step"] for s in states]
    assert len(states) == 5 and steps == sorted(steps)  # the mission, as it goes
    assert all(s["status"] == "running" for s in states)


def test_live_on_a_port_already_taken_is_one_line_before_anything_starts():
    port = free_port()
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", port))
        taken.listen()
        done = launch(str(LAUNCH / "navlab-1.toml"), *FAST, "--live", "--live-port", str(port))
    assert done.returncode == 2
    assert done.stderr == f"seeingeye: error: --live: port {port} is already taken on 127.0.0.1\n"
    assert "started" not in done.stdout
