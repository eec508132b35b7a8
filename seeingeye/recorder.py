"""The recorder process: everything under the run's namespace, into an MCAP file for Foxglove.

    python -m seeingeye.recorder --namespace NS --connect EP --out run.mcap

Foxglove decodes JSON, not msgpack, so every valid message is written twice: as JSON on
`/<key>` with a JSON Schema made from its dataclass, and as the raw msgpack on `raw/<key>`
(the Zenoh key in the channel's metadata) for replay. Garbage is kept raw only, and counted.
The views use Foxglove's own schemas: `/views/map` (foxglove.Grid, the known map) and
`/views/robots` (foxglove.SceneUpdate: robots coloured by role, the goal); with a camera,
`/views/camera` (foxglove.CompressedImage) and `/views/camera_marks` (foxglove.ImageAnnotations:
the LED spots and tracks detected in each frame). The file is
flushed every second and finished on SIGTERM; a SIGKILL loses at most the last second.
"""

from __future__ import annotations

import argparse
import base64
import dataclasses
import json
import logging
import signal
import sys
import threading
import time
import types
import typing
from collections import Counter
from pathlib import Path

import numpy as np
import zenoh
from mcap.writer import CompressionType, Writer

from seeingeye.bus import Bus, watch_end
from seeingeye.grid import FREE, OBSTACLE, Cell
from seeingeye.live import Live, LiveError
from seeingeye.messages import (
    Frame,
    KnownMap,
    Log,
    MessageError,
    Mission,
    Plan,
    Pose,
    decode,
    kind_of,
)

CELL = 0.10
FLUSH_EVERY = 1.0
log = logging.getLogger("recorder")


def json_schema(kind: type) -> dict:
    """A JSON Schema for a message dataclass (None travels as an empty array: one type a field)."""
    hints = typing.get_type_hints(kind)
    return {
        "type": "object",
        "title": kind.KIND,  # type: ignore[attr-defined]
        "properties": {f.name: _schema(hints[f.name]) for f in dataclasses.fields(kind)},
    }


def _schema(hint: object) -> dict:
    origin = typing.get_origin(hint)
    if origin in (types.UnionType, typing.Union):
        (inner,) = [a for a in typing.get_args(hint) if a is not type(None)]
        return _schema(inner)
    if hint is bytes:
        return {"type": "string", "contentEncoding": "base64"}
    simple = {bool: "boolean", int: "integer", float: "number", str: "string"}
    if hint in simple:
        return {"type": simple[hint]}  # type: ignore[index]
    if origin is tuple:
        return {"type": "array", "items": _schema(typing.get_args(hint)[0])}
    if origin is list:
        return {"type": "array", "items": _schema(typing.get_args(hint)[0])}
    raise TypeError(f"no schema for {hint!r}")


def as_json(message: object) -> dict:
    out = {}
    for k, v in dataclasses.asdict(message).items():
        if isinstance(v, bytes):
            v = base64.b64encode(v).decode("ascii")
        out[k] = [] if v is None else v
    return out


def _stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


_IDENTITY = {
    "position": {"x": 0.0, "y": 0.0, "z": 0.0},
    "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
}
_VIEW_SCHEMA = {"type": "object"}
_ROLE_COLOUR = {"observer": (0.2, 0.5, 1.0), "actor": (1.0, 0.6, 0.1)}


def grid_view(known: np.ndarray, ns: int) -> dict:
    """foxglove.Grid of the known map: x along rows k, y along columns j, 10 cm cells.

    Cell values: 0 free, 100 obstacle, −1 unknown (INT8), as occupancy grids colour them.
    """
    value = np.select([known == FREE, known == OBSTACLE], [0, 100], -1).astype(np.int8)
    data = np.ascontiguousarray(value.T)  # Foxglove rows run along y: our columns j
    return {
        "timestamp": _stamp(ns),
        "frame_id": "floor",
        "pose": _IDENTITY,
        "column_count": int(known.shape[0]),
        "cell_size": {"x": CELL, "y": CELL},
        "row_stride": int(known.shape[0]),
        "cell_stride": 1,
        "fields": [{"name": "occupancy", "offset": 0, "type": 2}],
        "data": base64.b64encode(data.tobytes()).decode(),
    }


def _entity(name: str, ns: int, **shapes: list) -> dict:
    entity: dict = {
        "timestamp": _stamp(ns),
        "frame_id": "floor",
        "id": name,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False,
        "metadata": [],
    }
    for kind in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts"):
        entity[kind] = shapes.get(kind, [])
    entity["models"] = []
    return entity


def _at(cell: Cell, z: float) -> dict:
    x, y = (cell[0] + 0.5) * CELL, (cell[1] + 0.5) * CELL
    return {"position": {"x": x, "y": y, "z": z}, "orientation": _IDENTITY["orientation"]}


def _colour(r: float, g: float, b: float, a: float = 1.0) -> dict:
    return {"r": r, "g": g, "b": b, "a": a}


_SEEN, _STALE, _LED = (
    _colour(0.1, 0.85, 0.1, 1.0),
    _colour(0.95, 0.15, 0.1, 1.0),
    _colour(1, 0.9, 0, 1),
)


def marks_view(frame: Frame, ns: int) -> dict:
    """foxglove.ImageAnnotations over a recorded frame: each LED spot found (yellow), each
    robot's track (a ring, green when seen in this frame, red when its pose is stale) and id."""
    stamp = _stamp(ns)
    circles, texts = [], []
    for robot, (u, v), seen in zip(frame.robots, frame.centres, frame.seen, strict=True):
        colour = _SEEN if seen else _STALE
        circles.append(
            {
                "timestamp": stamp,
                "position": {"x": u, "y": v},
                "diameter": 28.0,
                "thickness": 2.0,
                "fill_color": _colour(0, 0, 0, 0),
                "outline_color": colour,
            }
        )
        texts.append(
            {
                "timestamp": stamp,
                "position": {"x": u + 16, "y": v + 5},
                "text": robot,
                "font_size": 12.0,
                "text_color": colour,
                "background_color": _colour(0, 0, 0, 0.5),
            }
        )
    points = {
        "timestamp": stamp,
        "type": 1,  # POINTS
        "points": [{"x": u, "y": v} for u, v in frame.leds],
        "outline_color": _LED,
        "outline_colors": [],
        "fill_color": _LED,
        "thickness": 4.0,
    }
    return {"circles": circles, "points": [points] if frame.leds else [], "texts": texts}


def plan_view(plan: Plan, ns: int) -> dict:
    """foxglove.SceneUpdate of a step's plan: goal, targets, planned paths, frontier cells."""
    flat = {"x": CELL, "y": CELL, "z": 0.002}
    cubes = [
        {"pose": _at(c, 0.001), "size": flat, "color": _colour(1.0, 1.0, 0.3, 0.35)}
        for c in plan.frontier
    ]
    if plan.goal is not None:
        size = {"x": 0.08, "y": 0.08, "z": 0.02}
        cubes.append({"pose": _at(plan.goal, 0.01), "size": size, "color": _colour(0.1, 0.9, 0.2)})
    for target in plan.targets:
        if target[0] >= 0:
            size = {"x": 0.04, "y": 0.04, "z": 0.02}
            cubes.append({"pose": _at(target, 0.01), "size": size, "color": _colour(0.2, 0.5, 1)})
    lines = [
        {
            "type": 0,  # a line strip
            "pose": _IDENTITY,
            "thickness": 0.01,
            "scale_invariant": False,
            "points": [_at(c, 0.02)["position"] for c in path],
            "color": _colour(0.2, 0.5, 1.0),
            "colors": [],
            "indices": [],
        }
        for path in plan.paths
        if len(path) > 1
    ]
    return {"deletions": [], "entities": [_entity("plan", ns, cubes=cubes, lines=lines)]}


STUCK_COLOUR = (0.7, 0.2, 0.9)  # purple: alive, but its robot would not move
LOST_COLOUR = (0.9, 0.1, 0.1)  # red: its process died or went silent


def scene_view(
    poses: dict[str, Pose], roles: dict[str, str], lost: set[str], stuck: set[str], ns: int
) -> dict:
    """foxglove.SceneUpdate: a disc per robot, coloured by role, purple once stuck, red once
    lost otherwise."""
    spheres = []
    for robot, pose in sorted(poses.items()):
        r, g, b = _ROLE_COLOUR.get(roles.get(robot, ""), (0.6, 0.6, 0.6))
        if robot in stuck:
            r, g, b = STUCK_COLOUR
        elif robot in lost:
            r, g, b = LOST_COLOUR
        pose_at = {
            "position": {"x": pose.x, "y": pose.y, "z": 0.025},
            "orientation": _IDENTITY["orientation"],
        }
        size = {"x": 0.07, "y": 0.07, "z": 0.05}
        alpha = 0.3 if pose.stale else 0.9
        spheres.append({"pose": pose_at, "size": size, "color": _colour(r, g, b, alpha)})
    return {"deletions": [], "entities": [_entity("robots", ns, spheres=spheres)]}


class Recorder:
    """Writes samples as they come; one lock, since Zenoh calls from its own thread."""

    def __init__(
        self, path: Path, namespace: str, roles: dict[str, str], live: Live | None = None
    ) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.file = path.open("wb")
        self.writer = Writer(self.file, compression=CompressionType.ZSTD)
        self.writer.start(profile="", library="seeingeye")
        self.namespace = namespace
        self.roles = roles
        self.lock = threading.Lock()
        self.channels: dict[str, int] = {}
        self.schemas: dict[str, int] = {}
        self.counts: Counter[str] = Counter()
        self.dropped = 0
        self.poses: dict[str, Pose] = {}
        self.lost: set[str] = set()
        self.stuck: set[str] = set()
        self.last_scene = 0
        self.live = live  # the JSON channels also go to a Foxglove WebSocket as they come
        self.schema_text: dict[str, bytes] = {}

    def _channel(
        self, topic: str, encoding: str, schema: str | None, body: dict | None, key: str
    ) -> int:
        if topic not in self.channels:
            schema_id = 0
            if schema is not None:
                if schema not in self.schemas:
                    self.schema_text[schema] = json.dumps(body).encode()
                    self.schemas[schema] = self.writer.register_schema(
                        schema, "jsonschema", self.schema_text[schema]
                    )
                schema_id = self.schemas[schema]
            self.channels[topic] = self.writer.register_channel(
                topic, encoding, schema_id, {"zenoh_key": key}
            )
        return self.channels[topic]

    def _write(
        self,
        topic: str,
        encoding: str,
        schema: str | None,
        body: dict | None,
        key: str,
        data: bytes,
        ns: int,
    ) -> None:
        channel = self._channel(topic, encoding, schema, body, key)
        self.counts[topic] += 1
        self.writer.add_message(channel, ns, data, ns, sequence=self.counts[topic])
        if self.live is not None and encoding == "json":
            self.live.log(topic, schema, self.schema_text.get(schema or ""), data, ns)

    def on_sample(self, key: str, payload: bytes, ns: int) -> None:
        relative = key[len(self.namespace) + 1 :]
        with self.lock:
            self._write(f"raw/{relative}", "msgpack", None, None, key, payload, ns)
            kind = kind_of(relative)
            if kind is None:
                return
            try:
                message = decode(payload, kind)
            except MessageError:
                self.dropped += 1
                return
            text = json.dumps(as_json(message), allow_nan=False).encode()
            self._write(f"/{relative}", "json", kind.KIND, json_schema(kind), key, text, ns)
            if isinstance(message, KnownMap):
                from seeingeye.mapfile import parse_map

                known = parse_map("\n".join(message.rows), "map")
                view = json.dumps(grid_view(known, ns)).encode()
                self._write("/views/map", "json", "foxglove.Grid", _VIEW_SCHEMA, key, view, ns)
            elif isinstance(message, Frame):
                view = {
                    "timestamp": _stamp(ns),
                    "frame_id": "camera",
                    "data": base64.b64encode(message.data).decode("ascii"),
                    "format": message.format,
                }
                self._write(
                    "/views/camera",
                    "json",
                    "foxglove.CompressedImage",
                    _VIEW_SCHEMA,
                    key,
                    json.dumps(view).encode(),
                    ns,
                )
                self._write(
                    "/views/camera_marks",
                    "json",
                    "foxglove.ImageAnnotations",
                    _VIEW_SCHEMA,
                    key,
                    json.dumps(marks_view(message, ns)).encode(),
                    ns,
                )
            elif isinstance(message, Plan):
                view = json.dumps(plan_view(message, ns)).encode()
                self._write(
                    "/views/plan", "json", "foxglove.SceneUpdate", _VIEW_SCHEMA, key, view, ns
                )
            elif isinstance(message, Log):
                line = {
                    "timestamp": _stamp(ns),
                    "level": message.level,
                    "message": message.message,
                    "name": message.name,
                    "file": "",
                    "line": 0,
                }
                self._write(
                    "/views/log",
                    "json",
                    "foxglove.Log",
                    _VIEW_SCHEMA,
                    key,
                    json.dumps(line).encode(),
                    ns,
                )
            elif isinstance(message, Mission):
                self.lost = set(message.lost)
                self.stuck = set(message.stuck)
            elif isinstance(message, Pose) and relative.endswith("/pose"):
                self.poses[message.robot] = message
                if ns - self.last_scene > 50_000_000:  # 20 scenes a second at most
                    self.last_scene = ns
                    scene = scene_view(self.poses, self.roles, self.lost, self.stuck, ns)
                    self._write(
                        "/views/robots",
                        "json",
                        "foxglove.SceneUpdate",
                        _VIEW_SCHEMA,
                        key,
                        json.dumps(scene).encode(),
                        ns,
                    )

    def flush(self) -> None:
        with self.lock:
            self.writer.flush()

    def finish(self) -> None:
        with self.lock:
            self.writer.finish()
            self.file.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m seeingeye.recorder")
    parser.add_argument("--namespace", required=True)
    parser.add_argument("--connect", required=True)
    parser.add_argument(
        "--listen",
        default="tcp/127.0.0.1:0",
        help="where this process listens (its host's address)",
    )
    parser.add_argument("--security", help="the run's security file: TLS and access rules")
    parser.add_argument("--client", action="store_true", help="a client of the router at --connect")
    parser.add_argument("--out", required=True)
    parser.add_argument("--roles", default="", help="id=role,id=role (colours the robots)")
    parser.add_argument("--live", type=int, help="also serve Foxglove live on this port")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="recorder: %(message)s")
    roles = dict(p.split("=", 1) for p in args.roles.split(",") if "=" in p)
    live = None
    if args.live is not None:
        try:
            host = args.listen.split("/", 1)[-1].rsplit(":", 1)[0]  # where it listens, too
            live = Live(args.live, host)
            log.info("live: Foxglove WebSocket on %s", live.url)
        except LiveError as err:  # the recording matters more: it goes on without
            log.error("live view off: %s", err)
    recorder = Recorder(Path(args.out), args.namespace, roles, live)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    with Bus.of_process(args, "recorder") as bus:

        def receive(sample: zenoh.Sample) -> None:
            if sample.kind == zenoh.SampleKind.PUT:
                recorder.on_sample(str(sample.key_expr), sample.payload.to_bytes(), time.time_ns())

        bus.keep(bus.session.declare_subscriber(bus.key("**"), receive))
        bus.token("recorder")
        log.info("recording %s/** to %s", args.namespace, args.out)
        ended = threading.Event()
        watch_end(bus, ended)
        while not stop.wait(FLUSH_EVERY):
            if ended.is_set():
                time.sleep(0.5)  # the last messages are still on their way
                break
            recorder.flush()
    recorder.finish()
    if live is not None:
        live.stop()
    total = sum(recorder.counts.values())
    log.info(
        "wrote %d messages on %d channels to %s (%d undecodable)",
        total,
        len(recorder.channels),
        args.out,
        recorder.dropped,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
