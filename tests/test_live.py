"""A mission watched live: `launch --live` serves the recorder's channels to the Foxglove app
while the mission runs, read here by Foxglove's own client (`@foxglove/ws-protocol`)."""

import socket
import subprocess
import threading

import pytest
from app_ws import ensure_client, read_live, unavailable_reason
from conftest import launch
from foxglove_app import json_reader, normalize_byte_array
from test_processes import FAST, LAUNCH, start

from seeingeye.commands.launch import free_port

WATCHED = ["/mission", "/views/map", "/views/robots", "/views/plan", "/tf", "/plan"]


def watch(url: str, count: int = 3, seconds: float = 60) -> dict[str, list]:
    """Each watched topic's messages, decoded as the app decodes them: protobuf with the
    schema the server advertised, JSON by the app's JSON Schema rules."""
    from app_ws import decode

    channels, messages = read_live(url, count, seconds, WATCHED)
    # every channel the run carries was there when the client came (so none was advertised to
    # it in the SDK's window where a quick subscription is refused as an unknown channel)
    late = {topic: c["heard"] for topic, c in channels.items() if c["heard"]}
    assert not late, f"advertised after messages had come: {late}"
    readers = {
        topic: json_reader(c["schemaName"], c["schemaEncoding"], c["schema"].encode())
        for topic, c in channels.items()
        if c["encoding"] == "json"
    }
    got: dict[str, list] = {topic: [] for topic in WATCHED}
    for message in messages:
        topic = message["topic"]
        reader = readers.get(topic)
        value = reader(message["data"]) if reader else decode(channels[topic], message["data"])
        got[topic].append(value)
    return got


def check_views(got: dict[str, list]) -> None:
    """What the app's panels need of each view: every topic came, the Grid's data is whole rows
    of bytes, every robot is drawn with a pose, the plan's cells are objects."""
    for topic in WATCHED:
        assert got[topic], topic
    for grid in got["/views/map"]:
        data = normalize_byte_array(grid.data)
        assert grid.row_stride == grid.column_count * grid.cell_stride
        assert len(data) > 0 and len(data) % grid.row_stride == 0
    for scene in got["/views/robots"]:
        assert scene.entities
        for entity in scene.entities:
            assert all(c.HasField("pose") for c in entity.cylinders)
    for transforms in got["/tf"]:
        assert {t.parent_frame_id for t in transforms.transforms} == {"floor"}
    for plan in got["/plan"]:
        assert all(set(cell) == {"k", "j"} for path in plan["paths"] for cell in path["cells"])


def test_a_mission_launched_live_is_on_the_foxglove_websocket_while_it_runs():
    if ensure_client() is None:
        pytest.skip(unavailable_reason)
    port = free_port()
    # 0.1 s a step: the mission outlasts the client's start and subscription, even on a busy machine
    paced = ("--world", "grid", "--speed", "60")
    proc = start(str(LAUNCH / "navlab-1.toml"), *paced, "--live", "--live-port", str(port))
    lines: list[str] = []
    serving = threading.Event()

    def follow() -> None:
        for line in proc.stdout:
            lines.append(line)
            if "live: Foxglove WebSocket on" in line:
                serving.set()
        serving.set()  # the launcher ended: nothing more will come

    reader = threading.Thread(target=follow, daemon=True)
    reader.start()
    try:
        assert serving.wait(timeout=60), "the live view never started"
        got = watch(f"ws://127.0.0.1:{port}", count=5)
        proc.wait(timeout=120)
        reader.join(timeout=5)
    except subprocess.TimeoutExpired:
        pytest.fail("the mission did not end")
    finally:
        proc.kill()
    out = "".join(lines)
    assert proc.returncode == 0, out[-2000:]
    assert f"live: Foxglove WebSocket on ws://127.0.0.1:{port}" in out
    assert "mission reached" in out
    check_views(got)
    states = got["/mission"]  # 5 at least: the client reads until every topic has its 5
    steps = [s["step"] for s in states]
    assert len(states) >= 5 and steps == sorted(steps)  # the mission, as it goes
    assert all(s["status"] == "running" for s in states[:5])


def test_live_on_a_port_already_taken_is_one_line_before_anything_starts():
    port = free_port()
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", port))
        taken.listen()
        done = launch(str(LAUNCH / "navlab-1.toml"), *FAST, "--live", "--live-port", str(port))
    assert done.returncode == 2
    assert done.stderr == f"seeingeye: error: --live: port {port} is already taken on 127.0.0.1\n"
    assert "started" not in done.stdout
