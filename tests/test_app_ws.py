"""A foxglove-sdk WebSocket server, as the live view uses, read by a client we did not write:
Foxglove's own FoxgloveClient (npm @foxglove/ws-protocol) under node, through tests/app_ws.py."""

from __future__ import annotations

import json
import socket
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field

import app_ws
import foxglove
import pytest
from foxglove.channels import GridChannel
from foxglove.messages import (
    Grid,
    PackedElementField,
    PackedElementFieldNumericType,
    Timestamp,
    Vector2,
)

BASE_NS = 1_700_000_000_000_000_000  # log times: BASE_NS + the message's number, past 2**53
CELLS = b"\x00\x01\x02\x03"
STATUS_SCHEMA = {
    "type": "object",
    "properties": {
        "n": {"type": "integer"},
        "robot": {"type": "string"},
        "ok": {"type": "boolean"},
    },
}


@dataclass
class Live:
    url: str
    logged: int = 0  # messages logged on each channel so far
    lock: threading.Lock = field(default_factory=threading.Lock)


def grid(n: int) -> Grid:
    return Grid(
        timestamp=Timestamp(1_700_000_000, n),
        frame_id="map",
        column_count=2,
        cell_size=Vector2(x=0.5, y=0.5),
        row_stride=2,
        cell_stride=1,
        fields=[PackedElementField(name="v", offset=0, type=PackedElementFieldNumericType.Uint8)],
        data=CELLS,
    )


@pytest.fixture(scope="module")
def live() -> Iterator[Live]:
    if app_ws.ensure_client() is None:
        pytest.skip(app_ws.unavailable_reason)
    ctx = foxglove.Context()
    server = foxglove.start_server(name="seeingeye-test", host="127.0.0.1", port=0, context=ctx)
    grids = GridChannel("/map/grid", context=ctx)
    status = foxglove.Channel("/robot/status", schema=STATUS_SCHEMA, context=ctx)
    stop = threading.Event()
    state = Live(url=f"ws://127.0.0.1:{server.port}")

    def log() -> None:  # every 50 ms, for 15 s at most
        for n in range(300):
            if stop.is_set():
                return
            grids.log(grid(n), log_time=BASE_NS + n)
            status.log({"n": n, "robot": "r1", "ok": n % 2 == 0}, log_time=BASE_NS + n)
            with state.lock:
                state.logged = n + 1
            stop.wait(0.05)

    thread = threading.Thread(target=log, name="foxglove-log", daemon=True)
    thread.start()
    try:
        yield state
    finally:
        stop.set()
        thread.join(timeout=5)
        server.stop()
    assert not thread.is_alive()


def test_foxglove_client_decodes_the_protobuf_grid_and_the_json_status(live: Live) -> None:
    channels, messages = app_ws.read_live(live.url, count=3, seconds=10)

    assert set(channels) == {"/map/grid", "/robot/status"}
    grid_channel, status_channel = channels["/map/grid"], channels["/robot/status"]
    assert grid_channel["encoding"] == "protobuf"
    assert grid_channel["schemaName"] == "foxglove.Grid"
    assert grid_channel["schemaEncoding"] == "protobuf"  # a base64 FileDescriptorSet
    assert status_channel["encoding"] == "json"
    assert status_channel["schemaEncoding"] == "jsonschema"
    assert json.loads(status_channel["schema"]) == STATUS_SCHEMA  # jsonschema as text

    grids = [m for m in messages if m["topic"] == "/map/grid"]
    statuses = [m for m in messages if m["topic"] == "/robot/status"]
    assert len(grids) >= 3 and len(statuses) >= 3
    with live.lock:
        logged = live.logged
    for message in grids:
        decoded = app_ws.decode(grid_channel, message["data"])
        assert decoded.data == CELLS
        assert decoded.frame_id == "map"
        assert decoded.column_count == 2
        assert (decoded.row_stride, decoded.cell_stride) == (2, 1)
        assert decoded.cell_size.x == 0.5
        assert [(f.name, f.offset, f.type) for f in decoded.fields] == [("v", 0, 1)]
        n = decoded.timestamp.nanos
        assert 0 <= n < logged
        assert message["receiveTime"] == BASE_NS + n  # the log time, all 64 bits of it
    numbers = []
    for message in statuses:
        decoded = app_ws.decode(status_channel, message["data"])
        n = decoded["n"]
        assert decoded == {"n": n, "robot": "r1", "ok": n % 2 == 0}
        assert message["receiveTime"] == BASE_NS + n
        numbers.append(n)
    assert numbers == sorted(numbers) and len(set(numbers)) == len(numbers)


def test_foxglove_client_subscribes_to_the_named_topic_only(live: Live) -> None:
    channels, messages = app_ws.read_live(live.url, count=2, seconds=10, topics=["/robot/status"])

    assert set(channels) == {"/map/grid", "/robot/status"}  # both advertised
    assert {m["topic"] for m in messages} == {"/robot/status"}  # one subscribed
    assert len(messages) >= 2


def test_foxglove_client_says_when_it_cannot_connect() -> None:
    if app_ws.ensure_client() is None:
        pytest.skip(app_ws.unavailable_reason)
    with socket.socket() as sock:  # a loopback port that nothing listens on
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    with pytest.raises(RuntimeError, match="cannot connect"):
        app_ws.read_live(f"ws://127.0.0.1:{port}", count=1, seconds=3)
