"""The recorder process: everything under the run's namespace, into an MCAP file for Foxglove.

    python -m seeingeye.recorder --namespace NS --connect EP --out run.mcap [--config run.json]

Every valid message is written twice: as JSON on `/<key>` with the JSON Schema of
`json_view` (which the app's schema reader accepts), and as the raw msgpack on `raw/<key>` (the
Zenoh key in the channel's metadata) for replay. Garbage is kept raw only, and counted. The
views are foxglove-sdk typed messages in protobuf (`views`): `/views/map` (foxglove.Grid, the
known map rebuilt from the `map` stream's keyframes and deltas, at most `GRID_RATE` bytes of it
a second: every step on small maps, and always the last map), `/views/robots`
(foxglove.SceneUpdate), `/tf` (foxglove.FrameTransforms), `/views/plan`,
`/views/log` (foxglove.Log); with a camera, `/views/camera` (foxglove.CompressedImage) and
`/views/camera_marks` (foxglove.ImageAnnotations).

Log time is when the recorder got a message; publish time is the sender's `stamp` where the
message has one. With `--config` the file describes itself: a `seeingeye` metadata record (the
version, launch file, map, policy, team, git commit) and the launch file, the run's checked
configuration and the true map as attachments. The file is flushed every second and finished
on SIGTERM; a SIGKILL loses at most the last second.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import os
import queue
import signal
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np
import zenoh
from foxglove import messages as fm
from mcap.writer import CompressionType, Writer
from zenoh import ext

from base import logs
from base.bus import Bus, bus_arguments, history_of, watch_end
from base.errors import DISK_FULL
from base.launchfile import LaunchConfig
from base.logs import logger
from base.mapstream import MapFollower
from base.messages import (
    TOPICS,
    Bids,
    Frame,
    KnownMap,
    Leds,
    Log,
    MessageError,
    Mission,
    Plan,
    Pose,
    decode,
    kind_of,
)
from seeingeye import provenance, views
from seeingeye.history import (
    GAP_SCHEMA,
    GAPS,
    LATE,
    Gap,
    Gaps,
    Tail,
    Written,
    ask,
    sent_ns,
    source_of,
)
from seeingeye.json_view import as_json, json_schema
from seeingeye.live import Declared, Described, Live, LiveError

FLUSH_EVERY = 1.0
LATEST = 4e9  # seconds since the epoch (the year 2096): a sender's stamp beyond is no time
RESERVE = 2 << 20  # bytes held on the recorder's disk to finish a file when the disk fills
LOW_WATER = 2 << 20  # bytes free below which recording stops, the file finished whole
CATCH_UP = (0.5, 2.0)  # seconds after start: the caches asked (the peers met, and again)
ASK_AGAIN = (0.5, 1.0, 2.0, 4.0)  # seconds between the asks for a publisher's missed samples
SCENE_EVERY = 50_000_000  # ns: 20 robot scenes a second at most
GRID_RATE = 10_000_000  # bytes of Grid a second (5 a cell): 10⁴ cells every 5 ms, 10⁶ every 0.5 s
PROFILE = "seeingeye"
log = logger("recorder")
# the views drawn of each message kind (`Recorder._views`), with their foxglove types
VIEWS: dict[type, list[tuple[str, type]]] = {
    KnownMap: [("/views/map", fm.Grid)],
    Frame: [("/views/camera", fm.CompressedImage), ("/views/camera_marks", fm.ImageAnnotations)],
    Plan: [("/views/plan", fm.SceneUpdate)],
    Log: [("/views/log", fm.Log)],
    Pose: [("/views/robots", fm.SceneUpdate), ("/tf", fm.FrameTransforms)],
}
CAMERA_ONLY = {Frame, Leds}  # and the world's true poses, robot/*/truth


def _protobuf(view: object) -> Described:
    schema = view.get_schema()  # type: ignore[attr-defined]
    return schema.name, schema.encoding, schema.data


@functools.cache
def _json(kind: type) -> Described:
    return kind.KIND, "jsonschema", json.dumps(json_schema(kind)).encode()  # type: ignore[attr-defined]


def live_channels(config: LaunchConfig) -> list[Declared]:
    """Every decodable channel a run of `config` carries, for the live view to declare before
    a client connects: each put topic of the table, per robot where it has one, and its views."""
    robots = [r.id for r in config.robots]
    processes = [*robots, "world", "recorder"]
    if config.coordination != "auction":
        processes.append("coordinator")
    camera = config.camera != "perfect"
    if camera:
        processes.append("camera")
    kinds: list[type] = []
    declared: list[Declared] = []
    for topic in TOPICS:
        kind = topic.kind
        if topic.traffic != "put" or kind is None or (kind in CAMERA_ONLY and not camera):
            continue
        if kind is Bids and config.coordination != "auction":
            continue
        if topic.key.endswith("/truth") and not camera:
            continue
        names = processes if topic.key.startswith("log/") else robots
        keys = [topic.key.replace("*", n) for n in names] if "*" in topic.key else [topic.key]
        declared += [(f"/{key}", "json", _json(kind)) for key in keys]
        kinds += [kind] if kind not in kinds else []
    for kind in kinds:
        declared += [(view, "protobuf", _protobuf(cls)) for view, cls in VIEWS.get(kind, [])]
    return declared


class Recorder:
    """Writes samples as they come; one lock, since Zenoh calls from its own thread."""

    def __init__(
        self, path: Path, namespace: str, roles: dict[str, str], live: Live | None = None
    ) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.reserve = reserve(path.with_name(path.name + ".reserve"))
        self.stopped = ""  # why recording stopped (a full disk), "" while it goes on
        self.file = path.open("wb")
        self.writer = Writer(self.file, compression=CompressionType.ZSTD)
        self.writer.start(profile=PROFILE, library=f"seeingeye {provenance.version()}")
        self.namespace = namespace
        self.roles = roles
        self.lock = threading.Lock()
        self.channels: dict[str, int] = {}
        self.schemas: dict[str, int] = {}
        self.counts: Counter[str] = Counter()
        self.dropped = 0
        self.failed: Counter[str] = Counter()  # samples whose views raised, by key
        self.poses: dict[str, Pose] = {}
        self.truths: dict[str, Pose] = {}
        self.lost: set[str] = set()
        self.stuck: set[str] = set()
        self.last_scene = 0
        self.maps = MapFollower()
        self.grid_due = 0  # ns: the next Grid's earliest log time
        self.unshown: tuple[np.ndarray, str, int, int] | None = None  # the newest map not drawn
        self.live = live  # the decodable channels also go to a Foxglove WebSocket as they come
        self.recovered = 0  # samples that came late, from their publishers' histories

    def describe(self, metadata: dict[str, str], attachments: list[tuple[str, str, bytes]]) -> None:
        """The file's own description: one metadata record, and files attached."""
        now = time.time_ns()
        with self.lock:
            self.writer.add_metadata("seeingeye", metadata)
            for name, media_type, data in attachments:
                self.writer.add_attachment(now, now, name, media_type, data)

    def _channel(self, topic: str, encoding: str, schema: Described | None, key: str) -> int:
        if topic not in self.channels:
            schema_id = 0
            if schema is not None:
                name = schema[0]
                if name not in self.schemas:
                    self.schemas[name] = self.writer.register_schema(*schema)
                schema_id = self.schemas[name]
            self.channels[topic] = self.writer.register_channel(
                topic, encoding, schema_id, {"zenoh_key": key}
            )
        return self.channels[topic]

    def _write(
        self,
        topic: str,
        encoding: str,
        schema: Described | None,
        key: str,
        data: bytes,
        ns: int,
        sent: int,
    ) -> None:
        if self.stopped:
            return
        try:
            channel = self._channel(topic, encoding, schema, key)
            self.counts[topic] += 1
            self.writer.add_message(channel, ns, data, sent, sequence=self.counts[topic])
        except OSError as err:  # the disk is full: stop here, with what is written whole
            self.counts[topic] -= 1
            self.stopped = err.strerror or str(err)
            return
        if self.live is not None and encoding != "msgpack":
            self.live.log(topic, encoding, schema, data, ns)

    def _view(self, topic: str, view: object, key: str, ns: int, sent: int) -> None:
        self._write(topic, "protobuf", _protobuf(view), key, view.encode(), ns, sent)  # type: ignore[attr-defined]

    def on_sample(self, key: str, payload: bytes, ns: int) -> None:
        relative = key[len(self.namespace) + 1 :]
        with self.lock:
            self._write(f"raw/{relative}", "msgpack", None, key, payload, ns, ns)
            kind = kind_of(relative)
            if kind is None:
                return
            try:
                message = decode(payload, kind)
            except MessageError:
                self.dropped += 1
                return
            stamp = getattr(message, "stamp", None)
            sent = int(stamp * 1e9) if isinstance(stamp, float) and 0 < stamp < LATEST else ns
            text = json.dumps(as_json(message), allow_nan=False).encode()
            self._write(f"/{relative}", "json", _json(kind), key, text, ns, sent)
            self._views(relative, key, message, ns, sent)

    def _views(self, relative: str, key: str, message: object, ns: int, sent: int) -> None:
        if isinstance(message, KnownMap):
            known = self.maps.take(message)
            if known is None:
                return
            if ns < self.grid_due:  # drawn later, or at the end
                self.unshown = (known, key, ns, sent)
                return
            self.unshown = None
            self.grid_due = ns + int(5e9 * known.size / GRID_RATE)
            self._view("/views/map", views.grid(known, ns), key, ns, sent)
        elif isinstance(message, Frame):
            self._view("/views/camera", views.camera(message, sent), key, ns, sent)
            self._view("/views/camera_marks", views.marks(message, sent), key, ns, sent)
        elif isinstance(message, Plan):
            # the map is announced before its step's plan; without that step's map (lost,
            # or a gap until the next keyframe) the view draws no frontier, not an older one
            known = self.maps.known if self.maps.step == message.step else None
            self._view("/views/plan", views.plan(message, known, ns), key, ns, sent)
        elif isinstance(message, Log):
            self._view("/views/log", views.log(message, sent), key, ns, sent)
        elif isinstance(message, Mission):
            self.lost = set(message.lost)
            self.stuck = set(message.stuck)
        elif isinstance(message, Pose):
            if relative.endswith("/truth"):
                self.truths[message.robot] = message
                return
            self.poses[message.robot] = message
            if ns - self.last_scene > SCENE_EVERY:
                self.last_scene = ns
                scene = views.robots(self.poses, self.truths, self.roles, self.lost, self.stuck, ns)
                self._view("/views/robots", scene, key, ns, ns)
                self._view("/tf", views.transforms(self.poses, ns), key, ns, ns)

    def gap(self, gap: Gap) -> None:
        """A gap, written where it was found."""
        schema = ("record_gap", "jsonschema", json.dumps(GAP_SCHEMA).encode())
        with self.lock:
            self._write(GAPS, "json", schema, gap.key, gap.json(), gap.to_ns, gap.to_ns)

    def flush(self) -> None:
        """What is written so far onto the disk; and, while the disk has less than LOW_WATER
        free, recording stops (the file is then finished while it can be)."""
        with self.lock:
            if self.stopped:
                return
            try:
                self.writer.flush()
            except OSError as err:
                self.stopped = err.strerror or str(err)
                return
            free = disk_free(self.path)
            if free is not None and free < LOW_WATER:
                self.stopped = f"the disk is nearly full ({free / 1e6:.1f} MB free)"

    def finish(self) -> None:
        """The file finished: its last chunk, its index and summary (with the disk full, into
        the space the reserve held)."""
        with self.lock:
            if self.reserve is not None:
                self.reserve.unlink(missing_ok=True)
            if self.unshown is not None and not self.stopped:  # the last map, whatever the rate
                known, key, ns, sent = self.unshown
                self._view("/views/map", views.grid(known, ns), key, ns, sent)
            try:
                self.writer.finish()
                self.file.close()
            except OSError as err:  # torn: `record recover` reads what came before
                self.stopped = self.stopped or err.strerror or str(err)
                with contextlib.suppress(OSError):
                    self.file.close()


def reserve(path: Path) -> Path | None:
    """RESERVE bytes of the recorder's disk held in a file of their own, freed to finish the
    recording when the disk fills; None where they cannot be had."""
    try:
        with path.open("wb") as f:
            os.posix_fallocate(f.fileno(), 0, RESERVE)
    except (OSError, AttributeError):
        path.unlink(missing_ok=True)
        return None
    return path


def disk_free(path: Path) -> int | None:
    """Bytes free for us on the disk of `path`, if the system says."""
    try:
        st = os.statvfs(path.parent)
    except OSError:
        return None
    return st.f_bavail * st.f_frsize


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m seeingeye.recorder")
    bus_arguments(parser, config=False)
    parser.add_argument("--out", required=True)
    parser.add_argument("--config", help="the run's checked launch config (run.json)")
    parser.add_argument("--launch-file", default="", help="the launch file, attached")
    parser.add_argument("--live", type=int, help="also serve Foxglove live on this port")
    logs.add_argument(parser)
    args = parser.parse_args(argv)
    logs.setup("recorder", args.log_level)
    config = LaunchConfig.read_json(args.config) if args.config else None
    roles = {r.id: r.role for r in config.robots} if config is not None else {}
    live = None
    if args.live is not None:
        try:
            host = args.listen.split("/", 1)[-1].rsplit(":", 1)[0]  # where it listens, too
            live = Live(args.live, host, live_channels(config) if config is not None else ())
            log.info("live: Foxglove WebSocket on %s", live.url)
        except LiveError as err:  # the recording matters more: it goes on without
            log.error("live view off: %s", err)
    recorder = Recorder(Path(args.out), args.namespace, roles, live)
    if config is not None:
        recorder.describe(
            provenance.run_metadata(config, args.launch_file, args.namespace),
            provenance.attachments(config, args.launch_file),
        )
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    # a restarted recorder: the parts before this one, whose end the caches may send again
    before = [p for p in recording_parts(Path(args.out)) if p != Path(args.out)][: _index(args.out)]
    tail = Tail(before, history_of(args.config).seconds)
    for part in before:  # a killed recorder's reserve: its successor has its own
        part.with_name(part.name + ".reserve").unlink(missing_ok=True)
    gaps = Gaps()
    written = Written()
    misses: queue.Queue[tuple[str, int]] = queue.Queue()

    def missed(miss: ext.Miss) -> None:  # on Zenoh's thread: the asking is done elsewhere
        misses.put((str(miss.source), miss.nb))

    def lost(source: str) -> None:
        """A publisher's samples missing for good (holes among the sequence numbers written
        of it), each said once, as a gap."""
        count = written.holes(source) - gaps.reported[source]
        if count <= 0:
            return
        gap = gaps.missed(source, count, time.time_ns())
        recorder.gap(gap)
        log.warning(
            "missed %d messages on %s that no history held (in a silence of %.1f s)",
            gap.missed,
            gap.key,
            (gap.to_ns - gap.from_ns) / 1e9,
        )

    with Bus.of_process(args, "recorder") as bus:

        def receive(sample: zenoh.Sample) -> None:
            if sample.kind == zenoh.SampleKind.PUT:
                key = str(sample.key_expr)
                payload = sample.payload.to_bytes()
                now, sent = time.time_ns(), sent_ns(sample)
                source, sn = source_of(sample)
                if not written.first(source, sn):
                    return  # live and from a cache both
                gaps.heard_from(source, key, now)
                if tail.again(key, payload, sent):
                    return  # the part before holds it
                late = sent is not None and now - sent > LATE
                if late:  # recovered from its publisher's history: where it belongs
                    recorder.recovered += 1
                try:
                    recorder.on_sample(key, payload, sent if late else now)  # type: ignore[arg-type]
                except Exception:  # a view we could not draw: said once a key, the rest kept
                    recorder.failed[key] += 1
                    if recorder.failed[key] == 1:
                        log.exception("cannot record a view of %s (counted from now on)", key)

        subscriber = ext.declare_advanced_subscriber(
            bus.session, bus.key("**"), receive, recovery=ext.RecoveryConfig(heartbeat=True)
        )
        bus.keep(subscriber)
        bus.keep(subscriber.sample_miss_listener(missed))

        def recover() -> None:
            """What was sent before we came (late, or again), from every publisher's cache,
            once the session has met its peers and again; then each miss the subscriber gives
            up on is asked for once more, and what no cache holds is a gap."""
            start = time.monotonic()
            for at in CATCH_UP:
                if stop.wait(max(0.0, start + at - time.monotonic())):
                    return
                ask(bus.session, bus.key("**"), receive)
            while not stop.is_set():
                try:
                    source, _count = misses.get(timeout=0.5)
                except queue.Empty:
                    continue
                key = gaps.keys.get(source)
                # right after a freeze the session may not know the publisher's cache yet:
                # asked again a little later, while holes remain
                for pause in ASK_AGAIN:
                    if key is None or written.holes(source) <= gaps.reported[source]:
                        break
                    ask(bus.session, key, receive)
                    if stop.wait(pause):
                        return
                lost(source)

        threading.Thread(target=recover, name="recover", daemon=True).start()
        bus.token("recorder")
        log.info("recording %s/** to %s", args.namespace, args.out)
        if tail.end:
            log.info("going on after %s", ", ".join(p.name for p in before))
        ended = threading.Event()
        watch_end(bus, ended)
        while not stop.wait(FLUSH_EVERY):
            if ended.is_set():
                time.sleep(0.5)  # the last messages are still on their way
                break
            recorder.flush()
            if recorder.stopped:
                break
    for source in written.sources():  # holes no miss was said of
        lost(source)
    recorder.finish()
    if live is not None:
        live.stop()
    total = sum(recorder.counts.values())
    log.info(
        "wrote %d messages on %d channels to %s (%d undecodable%s; %d recovered from the "
        "publishers' histories, %d already in the part before, %d lost in %d gaps)",
        total,
        len(recorder.channels),
        args.out,
        recorder.dropped,
        f", {sum(recorder.failed.values())} without their views" if recorder.failed else "",
        recorder.recovered,
        tail.skipped,
        gaps.lost,
        len(gaps.found),
    )
    maps = recorder.maps
    if maps.gaps or maps.refused:
        log.warning(
            "the map stream: %d gaps (each waited for a keyframe), %d malformed messages",
            maps.gaps,
            maps.refused,
        )
    if recorder.stopped:
        log.error(
            "recording stopped: %s; %s holds the %d messages written before",
            recorder.stopped,
            args.out,
            total,
        )
        return DISK_FULL
    return 0


def recording_parts(path: Path) -> list[Path]:
    """The parts of the recording `path` belongs to, in order (`record info`'s rule)."""
    from seeingeye.commands.record import recording_parts as parts

    return parts(path.with_name(path.name.split(".part")[0] + path.suffix))


def _index(out: str) -> int:
    """How many parts come before `out`: 0 for run.mcap, 1 for run.part2.mcap, …"""
    stem = Path(out).stem
    number = stem.rsplit(".part", 1)[1] if ".part" in stem else ""
    return int(number) - 1 if number.isdigit() else 0


if __name__ == "__main__":
    sys.exit(main())
