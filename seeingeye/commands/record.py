"""`seeingeye record info|recover|layout|frame`: a recording's channels, schemas and message
counts; a cut file rebuilt; the Foxglove layout; one camera frame with its detections drawn."""

from __future__ import annotations

import argparse
from collections import Counter
from datetime import UTC, datetime
from pathlib import Path

from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from base.errors import InputError
from seeingeye.broken import BROKEN


def read_counts(path: Path) -> tuple[dict[int, Channel], dict[int, Schema], Counter[int], bool]:
    """Channels, schemas and message counts; reads a cut file linearly (complete = False)."""
    try:
        with path.open("rb") as f:
            summary = make_reader(f).get_summary()
        if summary is not None and summary.statistics is not None:
            return (
                summary.channels,
                summary.schemas,
                Counter(summary.statistics.channel_message_counts),
                True,
            )
    except BROKEN:
        pass
    channels: dict[int, Channel] = {}
    schemas: dict[int, Schema] = {}
    counts: Counter[int] = Counter()
    try:
        with path.open("rb") as f:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    counts[record.channel_id] += 1
    except BROKEN as err:
        if not channels:
            raise InputError(
                f"{path}: not a readable MCAP file ({err or type(err).__name__})"
            ) from err
    return channels, schemas, counts, False


def _when(ns: int) -> str:
    return datetime.fromtimestamp(ns / 1e9, tz=UTC).isoformat(timespec="milliseconds")


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return ""


def describe(path: Path) -> list[str]:
    """What an indexed file's summary says: its span, size, compression, what made it and
    what it carries besides messages; nothing for a cut file (it has no summary)."""
    try:
        with path.open("rb") as f:
            reader = make_reader(f)
            header, summary = reader.get_header(), reader.get_summary()
            metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    except BROKEN:
        return []
    if summary is None or summary.statistics is None:
        return []
    stats = summary.statistics
    span = (stats.message_end_time - stats.message_start_time) / 1e9
    packed = sum(c.compressed_size for c in summary.chunk_indexes)
    whole = sum(c.uncompressed_size for c in summary.chunk_indexes)
    kinds = sorted({c.compression or "none" for c in summary.chunk_indexes}) or ["none"]
    lines = [
        f"  duration {span:.1f} s, from {_when(stats.message_start_time)} "
        f"to {_when(stats.message_end_time)}",
        f"  size {_size(path.stat().st_size)}; {len(summary.chunk_indexes)} chunks, "
        f"{'/'.join(kinds)}, {_size(whole)} → {_size(packed)}",
        f"  written by {header.library or '?'} (profile {header.profile or 'none'})",
    ]
    run = metadata.get("seeingeye")
    if run:
        lines.append(
            f"  run: {run.get('launch_name', '?')} ({run.get('launch_file', '?')}), "
            f"map {Path(run.get('map', '?')).name}, {run.get('algorithm', '?')} + "
            f"{run.get('actor_policy', '?')}, {run.get('robots', '?')}; "
            f"seeingeye {run.get('version', '?')} at {run.get('git_commit', '?')[:12]}"
        )
    if summary.attachment_indexes:
        names = ", ".join(a.name for a in summary.attachment_indexes)
        lines.append(f"  attached: {names}")
    return lines


def info(args: argparse.Namespace) -> int:
    path = Path(args.file)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    channels, schemas, counts, complete = read_counts(path)
    print(
        f"{path}: {len(channels)} channels, {sum(counts.values())} messages"
        + ("" if complete else " (no summary: the file was cut; counted what is readable)")
    )
    for line in describe(path):
        print(line)
    for cid, channel in sorted(channels.items(), key=lambda kv: kv[1].topic):
        schema = schemas.get(channel.schema_id)
        name = schema.name if schema is not None else "-"
        print(f"  {channel.topic:32s} {channel.message_encoding:8s} {name:22s} {counts[cid]:7d}")
    if any(c.topic == "/record/gaps" for c in channels.values()):
        for line in gaps_of(path):
            print(line)
    parts = recording_parts(path)
    if len(parts) > 1:  # a restarted recorder went on in these (open them together in Foxglove)
        print("parts of this recording (`record play` plays them all, in order):")
        for part in parts:
            _, _, part_counts, whole = read_counts(part)
            print(f"  {part.name}: {sum(part_counts.values())} messages{'' if whole else ', cut'}")
    return 0


def gaps_of(path: Path) -> list[str]:
    """What the recorder found missing for good (`/record/gaps`, seeingeye.history), as lines."""
    import json

    found = []
    channel = None
    try:
        with path.open("rb") as f:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Channel) and record.topic == "/record/gaps":
                    channel = record.id
                elif isinstance(record, Message) and record.channel_id == channel:
                    found.append(json.loads(record.data))
    except BROKEN:
        pass
    if not found:
        return []
    lost = sum(int(g.get("missed", 0)) for g in found)
    lines = [
        f"gaps: {len(found)}, {lost} messages lost for good (no publisher's history held them)"
    ]
    for g in found:
        start = _when(g["from_ns"]) if g.get("from_ns") else "?"
        lines.append(f"  {g['key']}: {g['missed']} missed, from {start} to {_when(g['to_ns'])}")
    return lines


def recording_parts(path: Path) -> list[Path]:
    """A recording's files: run.mcap, then run.part2.mcap, run.part3.mcap … (a restarted
    recorder's), in order, those that exist."""
    base = path.stem.split(".part")[0]
    numbered = []
    for part in path.parent.glob(f"{base}.part*{path.suffix}"):
        n = part.stem[len(base) + len(".part") :]
        if n.isdigit():
            numbered.append((int(n), part))
    first = path.with_name(base + path.suffix)
    return [p for p in [first, *(p for _, p in sorted(numbered))] if p.is_file()]


def layout_json() -> str:
    """The project's Foxglove layout: the floor in 3D (map, robots, plan; /tf gives each
    robot's frame, to follow one), the camera's frames with their detections (with camera =
    "rendered" or a real camera), η, and the log."""
    import foxglove.layouts as fl

    three = fl.ThreeDeePanel(
        title="floor",
        config=fl.ThreeDeeConfig(
            fixed_frame="floor",
            follow_tf="floor",
            topics={  # each map cell carries its colour: unknown grey, free white, obstacle black
                "/views/map": fl.BaseRendererGridTopicSettings(
                    visible=True, color_mode="rgba-fields"
                ),
                "/views/plan": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
                "/views/robots": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
            },
        ),
    )
    eta = fl.PlotPanel(
        title="η", config=fl.PlotConfig(paths=[fl.PlotSeries(value="/mission.eta", label="η %")])
    )
    log = fl.LogPanel(title="log", config=fl.LogConfig(topic_to_render="/views/log"))
    camera = fl.ImagePanel(
        title="camera",
        config=fl.ImageConfig(
            image_mode=fl.ImageModeConfig(
                image_topic="/views/camera",
                annotations={"/views/camera_marks": fl.ImageAnnotationSettings(visible=True)},
            )
        ),
    )
    side = fl.SplitContainer(
        direction="column",
        items=[
            fl.SplitItem(proportion=1, content=camera),
            fl.SplitItem(proportion=1, content=eta),
            fl.SplitItem(proportion=1, content=log),
        ],
    )
    root = fl.SplitContainer(
        direction="row",
        items=[fl.SplitItem(proportion=2, content=three), fl.SplitItem(proportion=1, content=side)],
    )
    return fl.Layout(content=root).to_json()


def layout(args: argparse.Namespace) -> int:
    text = layout_json()
    if args.file == "-":
        print(text)
        return 0
    try:
        Path(args.file).write_text(text + "\n", encoding="utf-8")
    except OSError as err:
        raise InputError(f"{args.file}: cannot write: {err.strerror or err}") from err
    return 0


def recover(args: argparse.Namespace) -> int:
    """Rewrite what is readable of a cut recording into a complete, indexed file."""
    from mcap.writer import CompressionType, Writer

    source, target = Path(args.file), Path(args.out or f"{args.file}.recovered.mcap")
    if not source.is_file():
        raise InputError(f"{source}: no such file")
    if target.resolve() == source.resolve():
        raise InputError(f"{target}: recover writes a new file; give another --out")
    channels_found, _, _, _ = read_counts(source)  # a file that is no MCAP at all is refused
    if not channels_found:
        raise InputError(f"{source}: no channel could be read; nothing to recover")
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    written = 0
    try:
        out = target.open("wb")
    except OSError as err:
        raise InputError(f"{target}: cannot write: {err.strerror or err}") from err
    with out:
        writer = Writer(out, compression=CompressionType.ZSTD)
        writer.start(profile="", library="seeingeye recover")
        try:
            with source.open("rb") as f:
                for record in StreamReader(f, skip_magic=False).records:
                    if isinstance(record, Schema) and record.id not in schemas:
                        schemas[record.id] = writer.register_schema(
                            record.name, record.encoding, record.data
                        )
                    elif isinstance(record, Channel) and record.id not in channels:
                        channels[record.id] = writer.register_channel(
                            record.topic,
                            record.message_encoding,
                            schemas.get(record.schema_id, 0),
                            dict(record.metadata),
                        )
                    elif isinstance(record, Message) and record.channel_id in channels:
                        writer.add_message(
                            channels[record.channel_id],
                            record.log_time,
                            record.data,
                            record.publish_time,
                            record.sequence,
                        )
                        written += 1
        except BROKEN as err:
            print(f"{source}: stopped at the cut ({type(err).__name__}); kept what came before")
        writer.finish()
    print(f"wrote {target}: {written} messages on {len(channels)} channels")
    return 0


def frame(args: argparse.Namespace) -> int:
    """One recorded camera frame, `--at` seconds into the recording (default: half-way), as a
    PNG with its detections drawn as Foxglove draws `/views/camera_marks` over it."""
    import cv2
    import numpy as np

    from base.messages import Frame, MessageError, decode
    from seeingeye.views import LED_COLOUR, SEEN_COLOUR, STALE_COLOUR

    path = Path(args.file)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    frames: list[tuple[int, bytes]] = []
    try:
        with path.open("rb") as f:
            for _, channel, message in make_reader(f).iter_messages():
                if channel.topic.startswith("raw/") and channel.topic.endswith("camera/frame"):
                    frames.append((message.log_time, message.data))
    except BROKEN as err:
        raise InputError(f"{path}: not a readable MCAP file ({err or type(err).__name__})") from err
    if not frames:
        raise InputError(f"{path}: no camera frames (was the mission run with a camera?)")
    first, last = frames[0][0], frames[-1][0]
    at = first + (last - first) // 2 if args.at is None else first + int(args.at * 1e9)
    ns, data = min(frames, key=lambda f: abs(f[0] - at))
    try:
        shot = decode(data, Frame)
    except MessageError as err:
        raise InputError(
            f"{path}: the frame at {(ns - first) / 1e9:.1f} s is unreadable: {err}"
        ) from err
    image = cv2.imdecode(np.frombuffer(shot.data, np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise InputError(f"{path}: the frame at {(ns - first) / 1e9:.1f} s is not a JPEG")

    # drawn as the app draws /views/camera_marks (seeingeye.views.marks) over the frame
    def bgr(rgb: tuple[float, float, float]) -> tuple[int, int, int]:
        return int(255 * rgb[2]), int(255 * rgb[1]), int(255 * rgb[0])

    for u, v in shot.leds:
        cv2.circle(image, (round(u), round(v)), 2, bgr(LED_COLOUR), -1)
    for robot, (u, v), seen in zip(shot.robots, shot.centres, shot.seen, strict=True):
        rgb = bgr(SEEN_COLOUR if seen else STALE_COLOUR)
        cv2.circle(image, (round(u), round(v)), 14, rgb, 2)
        spot = (round(u + 16), round(v + 5))
        cv2.putText(image, robot, spot, cv2.FONT_HERSHEY_SIMPLEX, 0.45, rgb, 1)
    out = Path(args.out or path.with_suffix(".png"))
    if not cv2.imwrite(str(out), image):
        raise InputError(f"{out}: cannot write the PNG")
    seen = sum(shot.seen)
    print(
        f"{out}: the frame {(ns - first) / 1e9:.1f} s in, {len(shot.leds)} LED spots, "
        f"{seen} of {len(shot.robots)} robots seen"
    )
    return 0
