"""The Zenoh bus every process uses: loopback peers, one namespace per run, typed messages.

Measured traps this wrapper avoids (see shared/notes/zenoh.md): multicast scouting is off and
every peer listens, so peers find each other only through the endpoints they are given; the
session is closed on every exit path (an open callback subscriber hangs the interpreter at
exit); commands and reports use BLOCK congestion control (DROP lost 12 % flat out); a bad
payload is dropped and counted, never raised inside Zenoh's callback thread. Every publisher
keeps a history of what it sent (`History`), which the recorder recovers when it missed some.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import math
import re
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import TypeVar

import zenoh
from zenoh import ext

from base.logs import logger
from base.messages import (
    Log,
    MessageError,
    WrongKind,
    check_key,
    decode,
    encode,
    kind_of,
    topic_of,
)
from base.security import Security, access_rules, from_arg

log = logger("bus")

#: A run's key prefix: plain key-expression chunks, no wildcards or special characters.
NAMESPACE = re.compile(r"[A-Za-z0-9_-]+(/[A-Za-z0-9_-]+)*")
M = TypeVar("M")
CLIENT_WAIT = 15.0  # seconds a client waits for its router at start-up


def settings(
    listen: str = "tcp/127.0.0.1:0",
    connect: Iterable[str] = (),
    *,
    mode: str = "peer",
    security: Security | None = None,
    namespace: str = "",
    team: Iterable[str] = (),
) -> dict[str, object]:
    """A peer's (or router's, or client's) Zenoh settings, key path → value: it listens on
    `listen` (a client does not) and connects to `connect`, with no multicast scouting; with
    `security`, over TLS only, mutually authenticated, under the run's access rules (`tcp/`
    endpoints become `tls/` ones)."""
    listens, connects = ([] if mode == "client" else [listen]), list(connect)
    out: dict[str, object] = {"mode": mode}
    if security is not None:
        listens, connects = tls_endpoints(listens), tls_endpoints(connects)
        out["transport/link/protocols"] = ["tls"]
        out["transport/link/tls"] = security.tls()
        if security.acl:
            out["access_control"] = access_rules(namespace, security.team, security.coordination)
    out["scouting/multicast/enabled"] = False
    out["listen/endpoints"] = listens
    out["connect/endpoints"] = connects
    out["adminspace/enabled"] = True  # to read the port a :0 listener got
    # a hung (not dead) process is noticed after ~1 s, not the default 10 s (notes/zenoh.md)
    out["transport/link/tx/lease"] = 1000
    # the publishers' histories (zenoh-ext's advanced publishers) need their samples stamped
    out["timestamping/enabled"] = True
    if mode == "client":  # its router may still be starting: wait for it, within reason
        out["connect/timeout_ms"] = int(1000 * CLIENT_WAIT)
    out["connect/retry"] = {
        "period_init_ms": 100,
        "period_max_ms": 250,
        "period_increase_factor": 1.5,
    }
    names = sorted(set(team) | set(security.team if security is not None else ()))
    if names and namespace:  # a flooding member's messages dropped where they come in
        out["downsampling"] = [
            {"flows": ["ingress"], "messages": ["put"], "rules": limits(namespace, names)}
        ]
    return out


#: the most messages a second one member may put on one of its keys: 10 times what a busy
#: run does (a report 10 a second, a wheel sample every 5 ms); beyond, Zenoh drops them as they
#: come in, before any of our code sees them (a flooding member costs the team little)
RATES = {"report": 100.0, "goto": 100.0, "bids": 500.0, "drive": 2000.0, "log": 500.0}


def limits(namespace: str, names: Iterable[str]) -> list[dict[str, object]]:
    """Zenoh's downsampling rules: each member's own keys, at RATES."""
    from base.security import role_of

    rules: list[dict[str, object]] = []
    for name in names:
        rules.append({"key_expr": f"{namespace}/log/{name}", "freq": RATES["log"]})
        if role_of(name) == "agent":
            for kind in ("report", "goto", "bids", "drive"):
                rules.append({"key_expr": f"{namespace}/robot/{name}/{kind}", "freq": RATES[kind]})
    return rules


def config(flat: dict[str, object]) -> zenoh.Config:
    """A Zenoh configuration holding `settings(…)`."""
    c = zenoh.Config()
    for key, value in flat.items():
        c.insert_json5(key, json.dumps(value))
    return c


def tls_endpoints(endpoints: Iterable[str]) -> list[str]:
    """The same endpoints over TLS: `tcp/host:port` → `tls/host:port`."""
    return ["tls/" + e.removeprefix("tcp/") if e.startswith("tcp/") else e for e in endpoints]


@dataclass(frozen=True)
class History:
    """How much of what it sent each publisher keeps for a subscriber that missed it (the
    recorder, frozen or restarted: zenoh-ext's advanced publisher, a sample cache, and miss
    detection by heartbeat): `seconds` of it at the highest rate its topic can have in the run
    (poses and wheel samples every `period`, a step's messages a few times every `step`),
    within [MIN_SAMPLES, MAX_SAMPLES]; 0 seconds: none."""

    seconds: float = 15.0
    period: float = 0.005  # wall seconds: the camera's and the controller's
    step: float = 0.02  # wall seconds a step

    def samples(self, key: str) -> int:
        """The cache of the publisher of `key` (relative to the namespace)."""
        kind = kind_of(key)
        name = getattr(kind, "KIND", "")
        if name in ("pose", "drive"):
            rate = 1 / self.period
        elif name == "frame":
            rate = 2.0  # the camera records a frame or two a second
        elif name == "log":
            rate = 50.0  # a burst of log lines
        else:  # a step's: commands, reports (repeated), bids (repeated), map, plan, mission
            rate = max(4 / self.step, 10.0)
        count = math.ceil(self.seconds * rate)
        if name in ("known_map", "frame"):  # big ones: a keyframe may be 1 MB
            count = min(count, BIG_SAMPLES)
        return max(MIN_SAMPLES, min(MAX_SAMPLES, count))


MIN_SAMPLES, MAX_SAMPLES, BIG_SAMPLES = 16, 20_000, 300
NOISY = 100  # messages dropped on one key that make its sender noisy, said again at each ×10


def owner_of(key: str) -> str:
    """Who puts on a key (relative to the namespace): a robot's agent for `robot/<id>/…`, a
    process for its own `log/<name>`, else the role the topic table gives it."""
    parts = key.split("/")
    if len(parts) >= 2 and parts[0] in ("robot", "log", "alive"):
        return parts[1]
    topic = topic_of(key)
    return topic.says if topic is not None else "?"


HEARTBEAT = 0.5  # seconds: how soon a subscriber learns of a publisher's last samples


class Bus:
    """One process's session, with every key under `namespace/`. Use it as a context manager."""

    def __init__(
        self,
        namespace: str,
        *,
        listen: str = "tcp/127.0.0.1:0",
        connect: Iterable[str] = (),
        security: Security | None = None,
        client: bool = False,
        history: History | None = History(),
        team: Iterable[str] = (),
    ) -> None:
        """With `client`, a client of the router at `connect`: all its traffic through it.
        `history`: what every publisher keeps (None: plain puts, nothing kept)."""
        if not NAMESPACE.fullmatch(namespace):
            raise ValueError(f"bad namespace {namespace!r}")
        self.namespace = namespace.rstrip("/")
        mode = "client" if client else "peer"
        flat = settings(
            listen, connect, mode=mode, security=security, namespace=self.namespace, team=team
        )
        self.session = zenoh.open(config(flat))
        self.dropped: Counter[str] = Counter()
        self.closed = False
        self._lock = threading.Lock()
        self._keep: list[object] = []  # declared entities live as long as the bus
        self._subscribers: list[list] = []  # [key, callback, subscriber]: declared again on
        self._renewing = False  # a misdelivery (see `_misdelivered`)
        self.renewed = 0
        self._checked: set[tuple[str, type]] = set()  # keys published, found in the table
        self.history = history if history is not None and history.seconds > 0 else None
        self._publishers: dict[tuple[str, bool], object] = {}  # (key, block): its publisher
        self.sent: Counter[str] = Counter()  # messages put, by key (relative)
        self._loud = {NOISY * 10**k for k in range(12)}  # drop counts at which noise is said

    @classmethod
    def of_process(cls, args: argparse.Namespace, me: str) -> Bus:
        """The bus of a process started by the launcher, from its `--namespace`, `--listen`,
        `--connect`, `--security` (`me`'s credentials) and `--client` arguments, and the
        run's `--config` (how much history its publishers keep)."""
        return cls(
            args.namespace,
            listen=args.listen,
            connect=args.connect.split(",") if args.connect else [],  # routers: any of them
            security=from_arg(args.security, me),
            client=args.client,
            history=history_of(getattr(args, "config", None)),
            team=team_of(getattr(args, "config", None)),
        )

    def __enter__(self) -> Bus:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def close(self) -> None:
        self.closed = True
        if self.sent:  # the sender's own count, against which a recording is judged
            log.info(
                "sent %d messages on %d keys (%s)",
                sum(self.sent.values()),
                len(self.sent),
                ", ".join(f"{k} {n}" for k, n in sorted(self.sent.items())),
            )
        for publisher in self._publishers.values():
            with contextlib.suppress(zenoh.ZError):
                publisher.undeclare()  # type: ignore[attr-defined]
        self._publishers.clear()
        self._keep.clear()
        self._subscribers.clear()
        self.session.close()

    def key(self, suffix: str) -> str:
        return f"{self.namespace}/{suffix}"

    def endpoints(self) -> list[str]:
        """The locators this session listens on (the real port of a :0 listener)."""
        zid = str(self.session.info.zid())
        for reply in self.session.get(f"@/{zid}/peer", timeout=2.0):
            if reply.ok is not None:
                return list(json.loads(reply.ok.payload.to_bytes())["locators"])
        return []

    def publish(self, suffix: str, message: object, *, block: bool = True) -> None:
        """Send a message; BLOCK (the default) never drops it under congestion."""
        congestion = zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP
        if (suffix, type(message)) not in self._checked:
            check_key(suffix, type(message), "put")
            self._checked.add((suffix, type(message)))
        payload = encode(message)
        with self._lock:
            self.sent[suffix] += 1
        if self.history is None:
            self.session.put(self.key(suffix), payload, congestion_control=congestion)
            return
        publisher = self._publishers.get((suffix, block))
        if publisher is None:
            publisher = ext.declare_advanced_publisher(
                self.session,
                self.key(suffix),
                congestion_control=congestion,
                cache=ext.CacheConfig(self.history.samples(suffix)),
                sample_miss_detection=ext.MissDetectionConfig(heartbeat=HEARTBEAT),
                publisher_detection=True,
            )
            self._publishers[(suffix, block)] = publisher
        publisher.put(payload)  # type: ignore[attr-defined]

    def subscribe(self, suffix: str, kind: type[M], callback: Callable[[str, M], None]) -> None:
        """Call `callback(key, message)` for each valid message; drop and count the others."""
        check_key(suffix, kind, "put")

        def receive(sample: zenoh.Sample) -> None:
            key = str(sample.key_expr)
            if sample.kind == zenoh.SampleKind.DELETE:
                return
            try:
                message = decode(sample.payload.to_bytes(), kind)
            except WrongKind as err:
                self._misdelivered(key, err)
                return
            except MessageError as err:
                with self._lock:
                    self.dropped[key] += 1
                    count = self.dropped[key]
                if count == 1:
                    log.warning("dropped a message on %s: %s (counting further ones)", key, err)
                elif count >= NOISY and count in self._loud:  # 100, 1000, 10 000 …
                    relative = key[len(self.namespace) + 1 :]
                    log.warning(
                        "noise: %d messages dropped on %s from %s so far",
                        count,
                        relative,
                        owner_of(relative),
                    )
                return
            if (robot := getattr(message, "robot", None)) is not None and not self._addressed(
                key, robot
            ):
                self._misdelivered(key, WrongKind(f"{kind.KIND} of {robot!r}"))  # type: ignore[attr-defined]
                return
            try:
                callback(key, message)
            except Exception:  # Zenoh would print and swallow it; log it with its traceback
                log.exception("handler for %s failed", key)

        key = self.key(suffix)
        self._subscribers.append([key, receive, self.session.declare_subscriber(key, receive)])

    def _addressed(self, key: str, robot: str) -> bool:
        """Does a message about `robot` belong under `key`? Under `robot/<id>/…`, only <id>'s."""
        parts = key[len(self.namespace) + 1 :].split("/")
        return len(parts) < 2 or parts[0] != "robot" or parts[1] == robot

    def _misdelivered(self, key: str, err: MessageError) -> None:
        """Another key's message under `key`. Measured after a cut link came back: Zenoh
        resolved key-expression ids with the wrong table and went on delivering samples to
        another subscriber (in a peer mesh for good; at a router's client once, at the
        moment the link returned). The subscribers are declared again (new ids, sent to
        every session), once a second at most; that once, the run went on as uncut."""
        with self._lock:
            self.dropped[key] += 1
            if self._renewing or self.closed:
                return
            self._renewing = True
        if self.renewed < 3:  # then only counted: it may go on for the whole mission
            log.warning(
                "a message on %s belongs elsewhere (%s): declaring the subscribers again", key, err
            )
        threading.Thread(target=self._renew, daemon=True).start()

    def _renew(self) -> None:
        try:
            for entry in list(self._subscribers):
                if self.closed:
                    return
                old = entry[2]
                entry[2] = self.session.declare_subscriber(entry[0], entry[1])
                old.undeclare()
            self.renewed += 1
        except zenoh.ZError as err:
            log.warning("could not declare the subscribers again: %s", err)
        finally:
            time.sleep(1.0)
            with self._lock:
                self._renewing = False

    def keep(self, entity: object) -> None:
        """Hold a declared Zenoh entity (a subscriber made directly on `session`) until close."""
        self._keep.append(entity)

    def serve(self, suffix: str, handler: Callable[[zenoh.Query], None]) -> None:
        """Answer queries on `suffix` (a queryable) for as long as the bus is open."""
        check_key(suffix, None, "query")
        self._keep.append(self.session.declare_queryable(self.key(suffix), handler))

    def fetch(self, suffix: str, kind: type[M], *, timeout: float = 1.0) -> M | None:
        """One valid reply to a query on `suffix`, or None (no one answered, or garbage)."""
        check_key(suffix, kind, "query")
        for reply in self.session.get(self.key(suffix), timeout=timeout):
            if reply.ok is None:
                continue
            try:
                return decode(reply.ok.payload.to_bytes(), kind)
            except MessageError as err:
                self.dropped[self.key(suffix)] += 1
                log.warning("dropped a reply on %s: %s", suffix, err)
        return None

    def log_handler(self, name: str) -> logging.Handler:
        """A logging handler that also publishes each record on `log/<name>` (the recording's
        foxglove.Log view)."""
        return _BusLog(self, name)

    def token(self, name: str) -> None:
        """Declare this process alive as `alive/<name>` until the bus closes or the process dies."""
        self._keep.append(self.session.liveliness().declare_token(self.key(f"alive/{name}")))

    def is_alive(self, name: str, timeout: float = 0.3) -> bool:
        """Is `alive/<name>` declared now? (A query: it corrects a stale DELETE, which Zenoh
        can deliver after the token's new PUT when a cut link returns.)"""
        replies = self.session.liveliness().get(self.key(f"alive/{name}"), timeout=timeout)
        return any(reply.ok is not None for reply in replies)

    def watch_alive(self, callback: Callable[[str, bool], None]) -> None:
        """Call `callback(name, alive)` as tokens appear and vanish (history included)."""
        prefix = self.key("alive/")

        def change(sample: zenoh.Sample) -> None:
            name = str(sample.key_expr)[len(prefix) :]
            callback(name, sample.kind == zenoh.SampleKind.PUT)

        self._keep.append(
            self.session.liveliness().declare_subscriber(self.key("alive/*"), change, history=True)
        )


class _BusLog(logging.Handler):
    def __init__(self, bus: Bus, name: str) -> None:
        super().__init__()
        self.bus, self.name = bus, name

    def emit(self, record: logging.LogRecord) -> None:
        if self.bus.closed:  # the line still reaches the process's own output
            return
        level = min(5, max(1, record.levelno // 10))  # DEBUG 1 … CRITICAL 5
        try:
            message = Log(self.name, level, record.getMessage(), time.time())
            self.bus.publish(f"log/{self.name}", message, block=False)
        except Exception:  # a log line must never take a process down
            self.handleError(record)


def bus_arguments(
    parser: argparse.ArgumentParser, *, world: bool = False, config: bool = True
) -> None:
    """A process's bus options, as the launcher gives them (`Bus.of_process` reads them):
    the run's config and namespace, where it meets the others (`--connect`; the world
    listens where they meet, `world`), where it listens, its security file, a router's
    client."""
    if config:
        parser.add_argument("--config", required=True, help="the run's checked config (run.json)")
    parser.add_argument("--namespace", required=True, help="the run's key prefix")
    if world:
        parser.add_argument("--listen", required=True, help="where the others meet it")
        parser.add_argument("--connect", help="a router (or peer) to meet the others at")
    else:
        parser.add_argument("--connect", required=True, help="where the others are met")
        parser.add_argument(
            "--listen", default="tcp/127.0.0.1:0", help="where this process listens (its host's)"
        )
    parser.add_argument("--security", help="the run's security file: TLS and access rules")
    parser.add_argument("--client", action="store_true", help="a client of the router at --connect")


def team_of(config: str | None) -> list[str]:
    """The robots of a run, from its checked config (run.json), whose keys are rate-limited."""
    if not config:
        return []
    from base.launchfile import LaunchConfig

    try:
        return [r.id for r in LaunchConfig.read_json(config).robots]
    except (OSError, ValueError, KeyError, TypeError):
        return []


def history_of(config: str | None) -> History:
    """The history a run's publishers keep, from its checked config (run.json): `history`
    seconds at its camera period and step; the default without one."""
    if not config:
        return History()
    from base.launchfile import LaunchConfig

    try:
        run = LaunchConfig.read_json(config)
    except (OSError, ValueError, KeyError, TypeError):
        return History()
    return History(run.history, run.wall_period, run.wall_step)


def watch_end(bus: Bus, ended: threading.Event, grace: float = 20.0) -> None:
    """Set `ended` when the mission's final state is published, or when the coordinator, once
    seen alive, has been gone for `grace` seconds (the launcher restarts a dead one, which
    carries on): processes that serve the mission (world, recorder) stop on it."""
    from base.messages import Mission

    seen: set[str] = set()
    timers: list[threading.Timer] = []

    def on_mission(_key: str, mission: Mission) -> None:
        if mission.status != "running":
            ended.set()

    def on_alive(name: str, alive: bool) -> None:
        if name != "coordinator":
            return
        while timers:
            timers.pop().cancel()
        if alive:
            seen.add(name)
        elif name in seen:
            timer = threading.Timer(grace, ended.set)
            timer.daemon = True
            timers.append(timer)
            timer.start()

    bus.subscribe("mission", Mission, on_mission)
    bus.watch_alive(on_alive)
