"""`seeingeye record play FILE`: a recording back onto the bus, at its recorded pace.

A restarted recorder's parts (run.part2.mcap …) are played after run.mcap, in order. With
`--launch FILE` whose team has `[security] tls` and lasting `certs`, the replay joins that
team over TLS (as its router: see `_security`), so its members hear it.

Like `ros2 bag play`: every raw channel (`raw/<key>`, the msgpack exactly as it travelled) is
republished on its Zenoh key, under the recorded namespace or `--namespace`, with the gaps the
recorder saw, divided by `--speed`; so any subscriber (a coordinator under test, a Foxglove live
view, `seeingeye record` itself) sees the run again. With `--live` the other channels (the
protobuf views, the JSON messages) also go to a Foxglove WebSocket server (the app's "Open
connection", ws://127.0.0.1:8765), at the same pace.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter
from pathlib import Path

from mcap.reader import make_reader

from base.errors import InputError
from seeingeye.broken import BROKEN


def _messages(paths: list[Path]):
    """(log time ns, channel, schema, data) of every message of every part, in log-time
    order (a restarted recorder's parts follow one another in time)."""
    for path in paths:
        try:
            with path.open("rb") as f:
                reader = make_reader(f)
                for schema, channel, message in reader.iter_messages(log_time_order=True):
                    yield message.log_time, channel, schema, message.data
        except BROKEN as err:
            raise InputError(
                f"{path}: not a readable MCAP file ({err or type(err).__name__}); "
                f"try `seeingeye record recover`"
            ) from err


def _declared(paths: list[Path]) -> list:
    """The channels the live view will carry (all but raw/), from each part's summary; a part
    without one (a recorder killed) declares nothing: its channels come as they are met."""
    declared: dict[str, tuple] = {}
    for path in paths:
        try:
            with path.open("rb") as f:
                summary = make_reader(f).get_summary()
        except BROKEN:
            continue  # _messages says why, in one line
        if summary is None:
            continue
        for channel in summary.channels.values():
            if channel.topic.startswith("raw/") or channel.topic in declared:
                continue
            schema = summary.schemas.get(channel.schema_id)
            described = (schema.name, schema.encoding, schema.data) if schema else None
            declared[channel.topic] = (channel.topic, channel.message_encoding, described)
    return list(declared.values())


def _security(launch_file: str | None, tls: bool):
    """A replay onto a TLS team: the team of `launch_file`'s lasting certificates, seen as
    its router, the one name whose puts the access rules take on every key (a replay forwards
    what every role said). None: plain TCP."""
    if launch_file is None:
        if tls:
            raise InputError("--tls: name the team's launch file with --launch")
        return None
    from base.launchfile import load
    from base.security import Security, missing_certs, team_names

    config = load(launch_file)
    if not (config.tls or tls):
        return None
    if not config.certs:
        raise InputError(
            f"{launch_file}: a replay onto its TLS team needs lasting certificates "
            f"([security] certs; made by `seeingeye certs DIR --launch {launch_file}`)"
        )
    names = team_names(
        [r.id for r in config.robots],
        camera=config.camera != "perfect",
        recorder=True,
        routers=config.routers,
    )
    certs = Path(config.certs)
    if missing := missing_certs(certs, ["router"]):
        raise InputError(f"{certs}: no key pair for {', '.join(missing)}")
    return Security(certs, "router", names, config.coordination, config.acl)


def play(args: argparse.Namespace) -> int:
    from base.bus import NAMESPACE, Bus
    from seeingeye.commands.record import recording_parts

    path = Path(args.file)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    parts = recording_parts(path) if ".part" not in path.stem else [path]
    security = _security(args.launch, args.tls)
    if args.namespace and not NAMESPACE.fullmatch(args.namespace):
        raise InputError(f"--namespace {args.namespace!r}: use letters, digits, _ and -")
    speed = args.speed or 1.0
    live = None
    if args.live:
        from seeingeye.live import Live, LiveError

        try:
            live = Live(args.live_port, channels=_declared(parts))
        except LiveError as err:
            raise InputError(f"--live: {err}") from err
        print(f"live: Foxglove WebSocket on {live.url}", flush=True)
    sent: Counter[str] = Counter()
    listen = args.listen or "tcp/127.0.0.1:0"
    first_ns = None
    import zenoh

    try:
        bus = Bus(
            args.namespace or "replay",
            listen=listen,
            connect=args.connect or [],
            security=security,
        )
    except zenoh.ZError as err:
        raise InputError(f"cannot open the bus on {listen} ({err})") from err
    with bus:
        names = " + ".join(p.name for p in parts)
        print(f"play {names} at ×{speed:g} on {', '.join(bus.endpoints())}", flush=True)
        time.sleep(args.delay)  # subscribers that connect to us meet us first
        started = time.monotonic()
        for log_time, channel, schema, data in _messages(parts):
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
