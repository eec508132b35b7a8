"""`seeingeye record info FILE`: the channels of a recording, their schemas and message counts."""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from seeingeye.errors import InputError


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
    except (McapError, OSError, ValueError):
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
    except (McapError, OSError, ValueError, EOFError) as err:
        if not channels:
            raise InputError(f"{path}: not a readable MCAP file ({err})") from err
    return channels, schemas, counts, False


def info(args: argparse.Namespace) -> int:
    path = Path(args.file)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    channels, schemas, counts, complete = read_counts(path)
    print(
        f"{path}: {len(channels)} channels, {sum(counts.values())} messages"
        + ("" if complete else " (no summary: the file was cut; counted what is readable)")
    )
    for cid, channel in sorted(channels.items(), key=lambda kv: kv[1].topic):
        schema = schemas.get(channel.schema_id)
        name = schema.name if schema is not None else "-"
        print(f"  {channel.topic:32s} {channel.message_encoding:8s} {name:22s} {counts[cid]:7d}")
    return 0
