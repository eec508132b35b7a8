"""The ROS 2 message types we speak, from rosbags' typestore of ROS 2 Jazzy (the first release
whose rmw_zenoh keys carry type hashes), and a way to make one with only the fields that
matter: every other field gets its zero value, recursively.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import numpy as np
from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import (
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.base import Nodetype
from rosbags.typesys.store import Typestore

DISTRO = Stores.ROS2_JAZZY

_NUMPY = {
    "bool": np.bool_,
    "byte": np.uint8,
    "char": np.uint8,
    "int8": np.int8,
    "uint8": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "float32": np.float32,
    "float64": np.float64,
}


@cache
def store() -> Typestore:
    return get_typestore(DISTRO)


def _zero(node: tuple[Nodetype, Any]) -> Any:
    kind, spec = node
    if kind == Nodetype.BASE:
        name = spec[0]
        return "" if name in ("string", "wstring") else False if name == "bool" else 0
    if kind == Nodetype.NAME:
        return make(spec)
    inner, size = spec
    if inner[0] == Nodetype.BASE and inner[1][0] in _NUMPY:
        return np.zeros(size if kind == Nodetype.ARRAY else 0, dtype=_NUMPY[inner[1][0]])
    return [_zero(inner) for _ in range(size)] if kind == Nodetype.ARRAY else []


def make(typename: str, **fields: Any) -> Any:
    """A message of `typename` with `fields` set and every other field zero."""
    ts = store()
    _consts, defs = ts.fielddefs[typename]
    values = {name: fields.pop(name) if name in fields else _zero(node) for name, node in defs}
    if fields:
        raise TypeError(f"{typename} has no field {sorted(fields)}")
    return ts.types[typename](**values)


def cdr(message: Any, typename: str) -> bytes:
    """The message as CDR, with the 4-byte encapsulation header (little endian)."""
    return bytes(store().serialize_cdr(message, typename))


def rihs01(typename: str) -> str:
    """REP 2011's type hash, as rmw_zenoh's keys and rosbag2's metadata carry it."""
    return store().hash_rihs01(typename)


def time_of(seconds: float) -> Any:
    """builtin_interfaces/Time of a wall-clock time in seconds since the epoch."""
    # ROS 2's seconds are an int32: a stamp out of its range (or no number) is clamped
    ns = round(seconds * 1e9) if math.isfinite(seconds) else 0
    ns = min(max(0, ns), (2**31 - 1) * 1_000_000_000)
    return make("builtin_interfaces/msg/Time", sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(seconds: float, frame: str = "map") -> Any:
    return make("std_msgs/msg/Header", stamp=time_of(seconds), frame_id=frame)


def quaternion(theta: float) -> Any:
    """A rotation by `theta` about z."""
    return make("geometry_msgs/msg/Quaternion", z=math.sin(theta / 2), w=math.cos(theta / 2))


def pose(x: float, y: float, theta: float = 0.0, z: float = 0.0) -> Any:
    return make(
        "geometry_msgs/msg/Pose",
        position=make("geometry_msgs/msg/Point", x=x, y=y, z=z),
        orientation=quaternion(theta),
    )


_INFINITE = QosTime(sec=9223372036, nsec=854775807)  # RMW_DURATION_INFINITE, as rosbag2 writes it


def qos(latched: bool, depth: int = 10) -> Qos:
    """Reliable, keep last `depth`; transient local when `latched` (a late subscriber gets the
    last message: /map, /tf_static), else volatile."""
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=depth,
        reliability=QosReliability.RELIABLE,
        durability=QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
        deadline=_INFINITE,
        lifespan=_INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_INFINITE,
        avoid_ros_namespace_conventions=False,
    )
