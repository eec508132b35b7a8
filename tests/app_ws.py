"""A client we did not write for the live Foxglove WebSocket view: Foxglove's own FoxgloveClient
(npm @foxglove/ws-protocol) under node, run by tests/ws_app/read.mjs, which prints one JSON line
per event. This module installs it (npm ci, once), runs it, and decodes what it received."""

from __future__ import annotations

import base64
import fcntl
import functools
import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

APP = Path(__file__).resolve().parent / "ws_app"
READER = APP / "read.mjs"
NPM_CI_TIMEOUT = 180.0  # seconds; measured: under 1 s here, warm cache or cold

# why ensure_client() last returned None, for pytest.skip
unavailable_reason = ""


def _installed() -> bool:
    """Every dependency in package.json present in node_modules, at the version pinned there."""
    wanted = json.loads((APP / "package.json").read_text())["dependencies"]
    for name, version in wanted.items():
        manifest = APP / "node_modules" / name / "package.json"
        try:
            if json.loads(manifest.read_text()).get("version") != version:
                return False
        except (OSError, ValueError):
            return False
    return True


def ensure_client() -> Path | None:
    """The path of read.mjs, ready to run: `npm ci` in tests/ws_app first if its node_modules is
    missing or stale. None if node or npm is not installed (the reason in `unavailable_reason`).
    An npm ci that fails or outlasts its timeout raises RuntimeError: that is a broken set-up,
    not a missing tool."""
    global unavailable_reason
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        unavailable_reason = "node and npm are needed for the @foxglove/ws-protocol client"
        return None
    if _installed():
        return READER
    with open(APP / "package.json") as lock:  # one npm ci at a time, across processes
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not _installed():
            try:
                done = subprocess.run(
                    [npm, "ci", "--no-audit", "--no-fund"],
                    cwd=APP,
                    capture_output=True,
                    text=True,
                    timeout=NPM_CI_TIMEOUT,
                )
            except subprocess.TimeoutExpired as exc:
                raise RuntimeError(f"npm ci in {APP} took over {NPM_CI_TIMEOUT:.0f} s") from exc
            if done.returncode != 0 or not _installed():
                tail = (done.stdout + done.stderr).strip()[-2000:]
                raise RuntimeError(f"npm ci in {APP} failed ({done.returncode}): {tail}")
    return READER


def read_events(
    url: str, count: int, seconds: float, topics: list[str] | None = None
) -> list[dict[str, Any]]:
    """Every event line read.mjs printed, in order, the last one its "end"."""
    reader = ensure_client()
    if reader is None:
        raise RuntimeError(unavailable_reason)
    node = shutil.which("node") or "node"
    command = [node, str(reader), url, "--count", str(count), "--seconds", str(seconds)]
    for topic in topics or []:
        command += ["--topic", topic]
    done = subprocess.run(command, cwd=APP, capture_output=True, text=True, timeout=seconds + 20)
    if done.returncode != 0:
        raise RuntimeError(
            f"read.mjs exited {done.returncode}: {done.stderr.strip() or done.stdout[-500:]}"
        )
    events = [json.loads(line) for line in done.stdout.splitlines() if line.strip()]
    if not events or events[-1].get("event") != "end":
        raise RuntimeError(f"read.mjs printed no end line: {done.stdout[-500:]!r}")
    return events


def read_live(
    url: str,
    count: int,
    seconds: float,
    topics: list[str] | None = None,
    *,
    allow_errors: bool = False,
) -> tuple[dict[str, dict[str, Any]], list[dict[str, Any]]]:
    """What Foxglove's client saw of the server at `url`: the advertised channels by topic (each
    with "heard", the messages received before it), and the messages received (their `data` as
    bytes), `count` of them on every subscribed channel or whatever came within `seconds`.
    Subscribes to every channel, or only to `topics`. Raises RuntimeError if the client reported
    a message it could not parse, or the server an error status (a subscription it refused),
    unless allow_errors."""
    events = read_events(url, count, seconds, topics)
    errors = [event["message"] for event in events if event["event"] == "error"]
    # the server's own complaints: an error status (level 2) such as "Unknown channel ID"
    errors += [e["message"] for e in events if e["event"] == "status" and e["level"] >= 2]
    if errors and not allow_errors:
        raise RuntimeError(f"FoxgloveClient or the server reported errors: {errors}")
    channels = {}  # each with "heard": how many messages came before it was advertised
    heard = 0
    for event in events:
        if event["event"] == "advertise":
            channels[event["topic"]] = {**event, "heard": heard}
        heard += event["event"] == "message"
    messages = [
        {**event, "data": base64.b64decode(event["data"])}
        for event in events
        if event["event"] == "message"
    ]
    return channels, messages


@functools.lru_cache(maxsize=64)
def _protobuf_decoder(schema_name: str, schema: str):
    from mcap.records import Schema
    from mcap_protobuf.decoder import DecoderFactory

    # a factory of its own each time: DecoderFactory caches its message types by schema id
    record = Schema(id=1, name=schema_name, encoding="protobuf", data=base64.b64decode(schema))
    decoder = DecoderFactory().decoder_for("protobuf", record)
    if decoder is None:
        raise ValueError(f"no protobuf decoder for {schema_name}")
    return decoder


def decode(channel: dict[str, Any], data: bytes) -> Any:
    """A message's bytes as the channel advertised them: a protobuf message decoded with the
    channel's own FileDescriptorSet (base64 in the advertisement), or JSON."""
    encoding = channel["encoding"]
    if encoding == "protobuf":
        if channel.get("schemaEncoding") not in (None, "protobuf"):
            raise ValueError(f"protobuf channel with schemaEncoding {channel['schemaEncoding']}")
        return _protobuf_decoder(channel["schemaName"], channel["schema"])(data)
    if encoding == "json":
        return json.loads(data)
    raise ValueError(f"cannot decode the {encoding!r} encoding of {channel['topic']}")
