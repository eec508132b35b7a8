"""`seeingeye record export FILE --ros2 DIR`: a recording as a rosbag2 bag that `ros2 bag
play` takes: `DIR/metadata.yaml` and one MCAP file of profile `ros2`, every channel CDR with
its `ros2msg` schema (the definition and its dependencies, concatenated), written by rosbags'
writer from its ROS 2 Jazzy typestore, with the Statistics record, the `rosbag2` metadata
record and each channel's `offered_qos_profiles`.

It reads the recording's raw channels (`raw/<key>`, msgpack, exactly as they travelled) of
every part of a restarted recording, in order, and turns them into ROS 2 messages with
`topics.Ros2View`. A bag message's time is when the recorder received ours (its log time);
its header's stamp the sender's. A file cut mid-record gives what comes before the cut.
"""

from __future__ import annotations

import heapq
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import make_reader
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader
from rosbags.interfaces import Connection
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

from base.errors import InputError
from base.messages import MessageError, decode, kind_of
from seeingeye.broken import BROKEN
from seeingeye.ros2.topics import Ros2View
from seeingeye.ros2.types import DISTRO, cdr, store

RAW = "raw/"


@dataclass
class Exported:
    """What an export wrote: messages per ROS 2 topic, and what it could not read."""

    counts: Counter[str] = field(default_factory=Counter)
    unreadable: int = 0
    cut: list[str] = field(default_factory=list)  # parts that end mid-record
    first: int = 0  # log times (ns) of the first and last message read
    last: int = 0


def raw_messages(part: Path, cut: list[str]) -> Iterator[tuple[int, str, int, bytes]]:
    """(log time, key, publish time, payload) of a part's raw channels in log-time order: by
    the index when the file has one, else read linearly and sorted (a cut file)."""
    try:
        with part.open("rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is not None and summary.chunk_indexes:
                topics = [c.topic for c in summary.channels.values() if c.topic.startswith(RAW)]
                for _, channel, message in reader.iter_messages(topics=topics, log_time_order=True):
                    yield (
                        message.log_time,
                        channel.topic[len(RAW) :],
                        message.publish_time,
                        message.data,
                    )
                return
    except BROKEN:
        pass
    keys: dict[int, str] = {}
    items = []
    try:
        with part.open("rb") as f:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Channel) and record.topic.startswith(RAW):
                    keys[record.id] = record.topic[len(RAW) :]
                elif isinstance(record, Message) and record.channel_id in keys:
                    items.append(
                        (record.log_time, keys[record.channel_id], record.publish_time, record.data)
                    )
    except BROKEN as err:
        if not keys:
            raise InputError(
                f"{part}: not a readable MCAP file ({str(err) or type(err).__name__})"
            ) from err
        cut.append(part.name)
    items.sort(key=lambda item: item[0])
    yield from items


def export(
    parts: list[Path],
    out: Path,
    roles: dict[str, str] | None = None,
    progress: Callable[[int], None] | None = None,
) -> Exported:
    """The recording made of `parts` (in order) as a rosbag2 bag in the new folder `out`."""
    if out.exists():
        raise InputError(f"{out}: already exists; a bag is written into a new folder")
    if not out.parent.is_dir():
        raise InputError(f"{out.parent}: no such folder")
    done = Exported()
    view = Ros2View(roles)
    store()  # the typestore, before the folder exists: an error here leaves nothing behind
    writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.set_custom_data("seeingeye.source", ", ".join(p.name for p in parts))
    writer.set_custom_data("seeingeye.typestore", DISTRO.value)
    connections: dict[str, Connection] = {}
    read = 0
    try:
        writer.open()
        streams = [raw_messages(part, done.cut) for part in parts]
        for log_time, key, published, data in heapq.merge(*streams, key=lambda m: m[0]):
            read += 1
            if progress is not None and read % 5000 == 0:
                progress(read)
            kind = kind_of(key)
            if kind is None:
                continue
            try:
                message = decode(data, kind)
            except MessageError:
                done.unreadable += 1
                continue
            done.first = done.first or log_time
            done.last = log_time
            for item in view.take(key, message, published / 1e9):
                name, msgtype = item.topic.name, item.topic.msgtype
                connection = connections.get(name)
                if connection is None:
                    connection = writer.add_connection(
                        name, msgtype, typestore=store(), offered_qos_profiles=[item.topic.qos]
                    )
                    connections[name] = connection
                writer.write(connection, log_time, cdr(item.message, msgtype))
                done.counts[name] += 1
    finally:
        if writer.storage is not None:
            writer.close()
    done.unreadable += view.maps.refused
    return done
