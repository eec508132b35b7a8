"""`seeingeye record export FILE --ros2 DIR`: a recording (every part of it) as a rosbag2 bag
for ROS 2 tools (`seeingeye.ros2.bag`)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from base.errors import InputError
from seeingeye.commands.record import recording_parts


def export(args: argparse.Namespace) -> int:
    from seeingeye.ros2.bag import export as write_bag

    if not args.ros2:
        raise InputError("record export: say where the bag goes: --ros2 DIR (a new folder)")
    path = Path(args.file)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    parts = recording_parts(path)
    out = Path(args.ros2)
    t0 = time.perf_counter()
    done = write_bag(
        parts, out, progress=lambda n: print(f"  {n} messages read", end="\r", flush=True)
    )
    took = time.perf_counter() - t0
    bag = next(out.glob("*.mcap"), None)
    size = bag.stat().st_size if bag is not None else 0
    span = (done.last - done.first) / 1e9
    print(
        f"{out}: {sum(done.counts.values())} messages on {len(done.counts)} topics from "
        f"{len(parts)} part{'s' if len(parts) > 1 else ''} ({span:.1f} s of mission) in "
        f"{took:.1f} s, {size / 1e6:.1f} MB"
    )
    for name, count in sorted(done.counts.items()):
        print(f"  {name:32s} {count:7d}")
    notes = []
    if done.unreadable:
        notes.append(f"{done.unreadable} unreadable messages skipped")
    if done.cut:
        notes.append(f"cut (read up to the cut): {', '.join(done.cut)}")
    if notes:
        print(f"  ({'; '.join(notes)})")
    print(f"check it with ROS 2: ros2 bag info {out}; ros2 bag play {out}")
    return 0
