"""`seeingeye record play FILE`: a recording back onto the bus, at its recorded pace.

Like `ros2 bag play`: every raw channel (`raw/<key>`, the msgpack exactly as it travelled) is
republished on its Zenoh key, under the recorded namespace or `--namespace`, with the gaps the
recorder saw, divided by `--speed`; so any subscriber (a coordinator under test, a Foxglove live
view, `seeingeye record` itself) sees the run again. With `--live` the other channels (the
protobuf views, the JSON messages) also go to a Foxglove WebSocket server (the app's "Open
connection", ws://127.0.0.1:8765), at the same pace.
"""

from __future__ import annotations

import argparse
import struct
import time
from collections import Counter
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader

from seeingeye.errors import InputError


def _messages(path: Path):
    """(log time ns, channel, schema, data) of every message, in log-time order."""
    try:
        with path.open("rb") as f:
            reader = make_reader(f)
            for schema, channel, message in reader.iter_messages(log_time_order=True):
                yield message.log_time, channel, schema, message.data
    except (McapError, OSError, ValueError, struct.error) as err:
        raise InputError(
            f"{path}: not a readable MCAP file ({err or type(err).__name__}); "
            f"try `seeingeye record recover`"
        ) from err


def play(args: argparse.Namespace) -> int:
    from seeingeye.bus import NAMESPACE, Bus

    path = Path(args.file)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    if args.namespace and not NAMESPACE.fullmatch(args.namespace):
        raise InputError(f"--namespace {args.namespace!r}: use letters, digits, _ and -")
    speed = args.speed or 1.0
    live = None
    if args.live:
        from seeingeye.live import Live, LiveError

        try:
            live = Live(args.live_port)
        except LiveError as err:
            raise InputError(f"--live: {err}") from err
        print(f"live: Foxglove WebSocket on {live.url}", flush=True)
    sent: Counter[str] = Counter()
    listen = args.listen or "tcp/127.0.0.1:0"
    first_ns = None
    import zenoh

    try:
        bus = Bus(args.namespace or "replay", listen=listen, connect=args.connect or [])
    except zenoh.ZError as err:
        raise InputError(f"cannot open the bus on {listen} ({err})") from err
    with bus:
        print(f"play {path} at ×{speed:g} on {', '.join(bus.endpoints())}", flush=True)
        time.sleep(args.delay)  # subscribers that connect to us meet us first
        started = time.monotonic()
        for log_time, channel, schema, data in _messages(path):
            if first_ns is None:
                first_ns = log_time
            due = started + (log_time - first_ns) / 1e9 / speed
            pause = due - time.monotonic()
            if pause > 0:
                time.sleep(pause)
            if channel.topic.startswith("raw/"):
                key = channel.metadata.get("zenoh_key", "")
                relative = channel.topic[4:]
                if args.namespace or not key:
                    key = bus.key(relative)
                bus.session.put(key, data)
                sent[relative] += 1
            elif live is not None:  # the views (protobuf) and the readable JSON copies
                described = (
                    (schema.name, schema.encoding, schema.data) if schema is not None else None
                )
                live.log(channel.topic, channel.message_encoding, described, data, log_time)
        took = time.monotonic() - started
    if live is not None:
        live.stop()
    total = sum(sent.values())
    print(f"played {total} messages on {len(sent)} keys in {took:.1f} s", flush=True)
    return 0
