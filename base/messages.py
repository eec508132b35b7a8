"""Every message on the bus: its fields, their types, its schema version; one codec for all.

On the wire a message is a msgpack map: `kind` and `v` (the schema version) beside the fields.
Cells travel 0-based as [row, col], like every array inside the code. `decode` refuses what it
does not know — garbage, a truncated payload, another kind or version, a missing, extra or
ill-typed field — with a MessageError that says why; receivers drop and count those.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

import msgpack

from base.grid import Cell

VERSION = 2


class MessageError(ValueError):
    """A payload that is not a valid message of the expected kind."""


class WrongKind(MessageError):
    """A well-formed message of another kind than its key carries."""


@dataclass(frozen=True)
class Pose:
    """Where a robot is, as the camera (or the world's perfect camera) sees it; metres, radians;
    `stamp` is the wall-clock time of the measurement (seconds since the epoch)."""

    KIND: ClassVar[str] = "pose"
    robot: str
    x: float
    y: float
    theta: float
    stamp: float
    stale: bool = False  # the camera did not see the robot: x, y, θ are its last known pose
    leds: int = 0  # on `truth`: the robot's LEDs (bit n ring LED n; 8 body, 9 front)
    moved: int = -1  # grid world: the step of the last Goto carried out, or refused (-1: none)


@dataclass(frozen=True)
class Leds:
    """The camera asks a robot's agent to light (or darken) its three front LEDs."""

    KIND: ClassVar[str] = "leds"
    robot: str
    on: bool


@dataclass(frozen=True)
class Command:
    """The coordinator's order for one step: go to `cell` (the robot's own cell: stay)."""

    KIND: ClassVar[str] = "command"
    robot: str
    step: int
    cell: Cell
    target: Cell | None = None


@dataclass(frozen=True)
class Report:
    """An agent's end-of-step report: where it is, whether it reached its cell, what it sensed.

    `sensed` holds [row, col, state] triples (state −1, 0 or 1), empty for the actor.
    """

    KIND: ClassVar[str] = "report"
    robot: str
    step: int
    cell: Cell
    reached: bool
    sensed: list[tuple[int, int, int]]
    adrift: bool = False  # its serial link is down: it may still be driving, blind


@dataclass(frozen=True)
class Bids:
    """A robot's part in one step's auction (coordination = "auction"), one cumulative state
    re-sent until every live peer has acknowledged it, so a lost copy costs a repeat and a
    duplicate changes nothing. It grows: its sealed bid (`offered`: its row, float64 values
    packed little-endian, and the cells they are for; `key` names the frontier a C / NC row
    is over), its first claim (`claimed`: its target, the round it won it in, −1: none, its
    path planned before any reservation), its path planned again when the first crossed an
    earlier robot's move (`settled`: `again`), and, once its part of the step is made
    (`done`), whose states it holds (`heard`: their repeats stop). A path is its moves from
    the robot's cell, one letter each (U, D, L, R: up a row, down, left, right; "" for the
    cell alone; None: no path)."""

    KIND: ClassVar[str] = "bids"
    robot: str
    step: int
    offered: bool = False
    row: bytes = b""
    cells: list[Cell] = dataclasses.field(default_factory=list)
    key: int = 0
    claimed: bool = False
    target: Cell | None = None
    won: int = -1
    path: str | None = None
    settled: bool = False
    again: str | None = None
    done: bool = False
    heard: list[str] = dataclasses.field(default_factory=list)


@dataclass(frozen=True)
class Goto:
    """An agent's motion order to the world (grid-level motion: drive to that cell's centre)."""

    KIND: ClassVar[str] = "goto"
    robot: str
    step: int
    cell: Cell


@dataclass(frozen=True)
class WorldMap:
    """The world's true map, which the simulated radar reads: map-file rows."""

    KIND: ClassVar[str] = "world_map"
    rows: list[str]


@dataclass(frozen=True)
class Checkpoint:
    """An auction peer's mission state before a step (`coordinator.mission.Progress` and its
    referee's, as JSON text), for a restarted peer to carry on from (`agents.peer`)."""

    KIND: ClassVar[str] = "checkpoint"
    robot: str
    step: int  # the steps done: this is the state before step `step` + 1
    state: str


@dataclass(frozen=True)
class KnownMap:
    """The coordinator's fused known map at the start of a step, as a stream (`base.mapstream`):
    a keyframe (`states`: every cell, row by row) or the cells that changed since message
    `seq` − 1 of the same `origin` (`cells`: flat indices, row × cols + col; `states`: theirs).
    States are map-file characters: `#` obstacle, `.` free, `?` unknown."""

    KIND: ClassVar[str] = "known_map"
    step: int
    origin: str
    seq: int
    rows: int
    cols: int
    keyframe: bool
    cells: list[int]
    states: str


@dataclass(frozen=True)
class Plan:
    """What the coordinator decided for a step, for the record and the views.

    `targets` and `paths` follow `robots` (an observer with no target has an empty path and
    target [−1, −1]). F is the known map's (`base.grid.frontier_mask`): the views take it
    from the map. `frontier` is empty; recordings made before 2026-12-23 listed F's cells
    there, and still read.
    """

    KIND: ClassVar[str] = "plan"
    step: int
    robots: list[str]
    targets: list[Cell]
    paths: list[list[Cell]]
    goal: Cell | None
    eta: float
    gamma: float
    frontier: list[Cell] = dataclasses.field(default_factory=list)


@dataclass(frozen=True)
class Log:
    """A log line of a process, for the recording (foxglove.Log levels: 1 debug … 5 fatal)."""

    KIND: ClassVar[str] = "log"
    name: str
    level: int
    message: str
    stamp: float


@dataclass(frozen=True)
class Mission:
    """The mission's state, published by the coordinator every step and at the end.

    `status` is "running" or one of the step simulator's end statuses; `lost` names every robot
    the mission gave up on (process gone, silent or stuck) and `stuck` those of them whose
    process is alive but whose robot would not move; `actor_distance` is the actor's Manhattan
    distance to the goal in cells (−1 without an actor).
    """

    KIND: ClassVar[str] = "mission"
    step: int
    status: str
    eta: float
    alive: list[str]
    lost: list[str]
    actor_distance: int = -1
    actor_moves: int = 0
    stuck: list[str] = dataclasses.field(default_factory=list)


@dataclass(frozen=True)
class Drive:
    """One sample of a robot's inner loop (SPEC §6), for the record and Foxglove's plots:
    the reference point, the controller's (v, ω) as `speed` and `omega`, the wheel speeds
    sent (steps/s), how late the sample ran (wall seconds) and whether it held the robot for
    want of a fresh pose."""

    KIND: ClassVar[str] = "drive"
    robot: str
    step: int
    k: int
    x_ref: float
    y_ref: float
    speed: float  # v, m/s (`v` on the wire is the schema version)
    omega: float
    left: int
    right: int
    late: float
    stale: bool
    stamp: float


@dataclass(frozen=True)
class Unattended:
    """The world sees a robot driving (`left`, `right`: its wheel speeds, steps/s) while nothing
    has come over its link for `quiet` wall seconds: its agent is dead or hung, and an e-puck
    has no watchdog. Said again every second while it lasts; the launcher stops the robot."""

    KIND: ClassVar[str] = "unattended"
    robot: str
    left: int
    right: int
    quiet: float
    stamp: float


@dataclass(frozen=True)
class Frame:
    """A camera frame for the record (reduced: smaller, JPEG) and what was detected in it, in
    the reduced frame's pixels: the LED spots, and each track's centre and whether it was
    seen in this frame (the recorder draws them as foxglove.ImageAnnotations)."""

    KIND: ClassVar[str] = "frame"
    stamp: float
    width: int
    height: int
    format: str  # "jpeg"
    data: bytes
    leds: list[tuple[float, float]] = dataclasses.field(default_factory=list)
    robots: list[str] = dataclasses.field(default_factory=list)
    centres: list[tuple[float, float]] = dataclasses.field(default_factory=list)  # robots'
    seen: list[bool] = dataclasses.field(default_factory=list)  # robots'


MESSAGES: dict[str, type] = {
    m.KIND: m
    for m in (
        Pose,
        Command,
        Report,
        Bids,
        Goto,
        WorldMap,
        Checkpoint,
        KnownMap,
        Plan,
        Log,
        Mission,
        Drive,
        Leds,
        Unattended,
        Frame,
    )
}


@dataclass(frozen=True)
class Topic:
    """A key under the run's namespace (`*`: any one robot's id), the message type it carries,
    how it travels and the role that owns it: "coordinator", "world" (the world and the
    camera), "agent" (a robot's own agent, for its own `robot/<id>/...` keys) or "everyone"
    (each process its own `<key>/<name>`); `auction`: in auction mode the agents own it instead
    of the coordinator (each for its own robot).

    `traffic` is "put" (the owner puts, everyone hears), "query" (the owner serves it: it alone
    declares the queryable and replies; everyone may ask) or "token" (a liveliness token)."""

    key: str
    kind: type | None
    says: str
    auction: bool = False
    traffic: str = "put"


#: The one table of what travels where and who owns it: receivers that take everything (the
#: recorder) find a key's type here, and the access rules (`base.security`) who may put it,
#: serve it or declare it.
TOPICS: list[Topic] = [
    Topic("robot/*/pose", Pose, "world"),
    Topic("robot/*/truth", Pose, "world"),  # the simulated world's true pose, beside the camera's
    Topic("robot/*/drive", Drive, "agent"),
    Topic("robot/*/leds", Leds, "world"),  # the camera asks an agent to light its LEDs
    Topic("robot/*/unattended", Unattended, "world"),  # a robot driving with nobody at its link
    Topic("camera/frame", Frame, "world"),
    Topic("robot/*/cmd", Command, "coordinator", auction=True),
    Topic("robot/*/report", Report, "agent"),
    Topic("robot/*/bids", Bids, "agent"),
    Topic("robot/*/goto", Goto, "agent"),
    Topic("map", KnownMap, "coordinator", auction=True),
    Topic("plan", Plan, "coordinator", auction=True),
    Topic("log/*", Log, "everyone"),  # each process its own, log/<name>
    Topic("mission", Mission, "coordinator", auction=True),
    # the true map, which every agent's radar reads: the world's, or the camera's when it runs
    Topic("world/map", WorldMap, "world", traffic="query"),
    # a robot's past reports, asked for by the auction's peers that missed one
    Topic("robot/*/history/*", Report, "agent", traffic="query"),
    # an auction peer's state before its current step, asked for by a restarted peer
    Topic("robot/*/checkpoint", Checkpoint, "agent", traffic="query"),
    Topic("alive/*", None, "everyone", traffic="token"),  # each process its own, alive/<name>
]


def topic_of(key: str) -> Topic | None:
    """The table's topic of a key relative to the namespace (a key with `*` where the table
    has one matches too), or None for a key the table does not hold."""
    parts = key.split("/")
    for topic in TOPICS:
        want = topic.key.split("/")
        if len(want) == len(parts) and all(w in ("*", p) for w, p in zip(want, parts, strict=True)):
            return topic
    return None


def kind_of(key: str) -> type | None:
    """The message type put on a key relative to the namespace, or None for an unknown key."""
    topic = topic_of(key)
    return topic.kind if topic is not None and topic.traffic == "put" else None


def check_key(key: str, kind: type | None, traffic: str) -> None:
    """Refuse (ValueError: a bug, not bad input) a key the table does not hold for this
    traffic and type: every key a process uses is one of the table's."""
    topic = topic_of(key)
    if topic is None or topic.traffic != traffic or (kind is not None and topic.kind is not kind):
        held = f"{topic.traffic} of {getattr(topic.kind, '__name__', None)}" if topic else "nothing"
        want = f"{traffic} of {getattr(kind, '__name__', None)}"
        raise ValueError(f"{key}: the topic table (base.messages.TOPICS) holds {held}, not {want}")


M = TypeVar("M")


def _kind(message_type: type) -> str:
    """A message type's KIND ("" for any other type)."""
    kind = getattr(message_type, "KIND", "")
    return kind if isinstance(kind, str) else ""


def encode(message: object) -> bytes:
    """A message as msgpack bytes, with its kind and schema version."""
    name = _kind(type(message))
    if not dataclasses.is_dataclass(message) or name not in MESSAGES:
        raise TypeError(f"not a bus message: {message!r}")
    body = {"kind": name, "v": VERSION}
    # fields are plain values, lists and tuples: no need for asdict's deep copy (0.2 ms a Plan)
    body.update((f.name, getattr(message, f.name)) for f in dataclasses.fields(message))
    return msgpack.packb(body, use_bin_type=True)


def decode(payload: bytes, kind: type[M]) -> M:
    """The message of type `kind` in `payload`, checked field by field, or MessageError."""
    try:
        body = msgpack.unpackb(payload, raw=False, strict_map_key=True)
    except (ValueError, TypeError) as err:  # msgpack's errors, bad UTF-8, non-string keys
        raise MessageError(f"not msgpack: {err}") from err
    if not isinstance(body, dict):
        raise MessageError(f"expected a map, got {type(body).__name__}")
    name = _kind(kind)
    if body.get("kind") != name:
        raise (WrongKind if isinstance(body.get("kind"), str) else MessageError)(
            f"expected kind {name!r}, got {body.get('kind')!r}"
        )
    if body.get("v") != VERSION:
        raise MessageError(f"schema version {body.get('v')!r}, this build reads {VERSION}")
    fields = _fields(typing.cast(type, kind))
    extra = body.keys() - fields.keys() - {"kind", "v"}
    if extra:
        raise MessageError(f"{name}: unknown fields {sorted(extra)}")
    values = {}
    for field, (check, required) in fields.items():
        if field not in body:
            if required:
                raise MessageError(f"{name}: missing field {field!r}")
            continue
        try:
            values[field] = check(body[field])
        except MessageError as err:
            raise MessageError(f"{name}.{field}: {err}") from None
    return kind(**values)


Check = Callable[[Any], Any]


@functools.cache
def _fields(kind: type) -> dict[str, tuple[Check, bool]]:
    """Each field's checker and whether it is required, built once per kind (get_type_hints
    evaluates every annotation: doing it per message cost 60 µs a pose)."""
    hints = typing.get_type_hints(kind)
    return {f.name: (_checker(hints[f.name]), _required(f)) for f in dataclasses.fields(kind)}


def _required(f: dataclasses.Field) -> bool:
    return f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING


def _checker(hint: Any) -> Check:
    """A function giving `value` as the annotated type, or raising MessageError; msgpack lists
    become tuples for cells."""
    origin = typing.get_origin(hint)
    if origin in (types.UnionType, typing.Union):
        (inner,) = [o for o in typing.get_args(hint) if o is not type(None)]
        some = _checker(inner)
        return lambda value: None if value is None else some(value)
    if hint is bool:
        return _boolean
    if hint is int:
        return _integer
    if hint is float:
        return _number
    if hint is str:
        return _string
    if hint is bytes:
        return _bytes
    if origin is tuple and all(h is int for h in typing.get_args(hint)):
        return _ints(len(typing.get_args(hint)))
    if origin is tuple:
        items = [_checker(h) for h in typing.get_args(hint)]

        def fixed(value: Any) -> tuple[Any, ...]:
            if not isinstance(value, list | tuple) or len(value) != len(items):
                raise MessageError(f"expected {len(items)} items, got {value!r}")
            return tuple(check(v) for check, v in zip(items, value, strict=True))

        return fixed
    if origin is list:
        (item,) = [_checker(h) for h in typing.get_args(hint)]

        def some_list(value: Any) -> list[Any]:
            if not isinstance(value, list | tuple):
                raise MessageError(f"expected a list, got {type(value).__name__}")
            return [item(v) for v in value]

        return some_list
    raise TypeError(f"no check for {hint!r}")  # a programming error in this module


def _ints(n: int) -> Check:
    """A tuple of `n` integers (cells, sensed triples): the commonest item, checked in one
    pass (the general path cost 4 µs a cell)."""

    def ints(value: Any) -> tuple[int, ...]:
        if type(value) not in (list, tuple) or len(value) != n:
            raise MessageError(f"expected {n} items, got {value!r}")
        if not all(type(v) is int for v in value):  # bools are no integers here
            return tuple(_integer(v) for v in value)  # raises, naming the bad one
        return tuple(value)

    return ints


def _boolean(value: Any) -> bool:
    if not isinstance(value, bool):
        raise MessageError(f"expected a boolean, got {value!r}")
    return value


def _integer(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise MessageError(f"expected an integer, got {value!r}")
    return value


def _number(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MessageError(f"expected a number, got {value!r}")
    if not math.isfinite(value):
        raise MessageError(f"expected a finite number, got {value!r}")
    return float(value)


def _bytes(value: Any) -> bytes:
    if not isinstance(value, bytes):
        raise MessageError(f"expected bytes, got {type(value).__name__}")
    return value


def _string(value: Any) -> str:
    if not isinstance(value, str):
        raise MessageError(f"expected a string, got {value!r}")
    return value
