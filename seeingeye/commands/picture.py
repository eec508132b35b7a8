"""`seeingeye record plot|video`: a recorded mission drawn from above, at one step as a PNG or
at every step as an MP4, from the recording's raw channels alone (`raw/<key>`, msgpack).

A step's picture shows the known map the coordinator announced at that step, its plan, the
mission's state, and each robot at its newest pose at or before the map's message. After the
last map, a recording of a finished mission has one more step: the end, with the last map
updated by the final reports and the final mission's status.
"""

from __future__ import annotations

import argparse
import bisect
import math
import sys
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader

from base.errors import InputError
from base.floor import cell_at
from base.grid import Cell, frontier_mask
from base.mapstream import MapFollower
from base.messages import (
    KnownMap,
    MessageError,
    Mission,
    Plan,
    Pose,
    Report,
    decode,
    kind_of,
)
from seeingeye.broken import BROKEN
from seeingeye.picture import Robot, Scene, draw

FPS = 5.0
HOLD = 2.0  # seconds the video holds its last frame


@dataclass
class Recording:
    """What the pictures need of a recording, in log-time order (times in ns)."""

    name: str
    maps: dict[int, tuple[int, np.ndarray]] = field(default_factory=dict)  # step: (ns, known)
    plans: dict[int, Plan] = field(default_factory=dict)
    missions: list[tuple[int, Mission]] = field(default_factory=list)
    pose_times: dict[str, list[int]] = field(default_factory=lambda: defaultdict(list))
    poses: dict[str, list[Pose]] = field(default_factory=lambda: defaultdict(list))
    reports: dict[str, list[Report]] = field(default_factory=lambda: defaultdict(list))
    robots: set[str] = field(default_factory=set)
    unreadable: int = 0  # payloads that did not decode: skipped
    cut: bool = False  # the file ends mid-record: what came before was read

    def steps(self) -> list[int]:
        """The steps that can be drawn: every map's, then the end's if the mission ended."""
        steps = sorted(self.maps)
        end = self.end()
        if end is not None and end[1].step > steps[-1]:
            steps.append(end[1].step)
        return steps

    def end(self) -> tuple[int, Mission] | None:
        """The final mission message (the first copy of it), if the mission ended."""
        return next(((ns, m) for ns, m in self.missions if m.status != "running"), None)

    def roles(self) -> dict[str, str]:
        """Each robot's role: an observer is planned for (Plan.robots) or senses cells after
        step 0 (at step 0 every robot reports its SV, the actor too); every other robot of
        the recording is an actor."""
        observers = {r for plan in self.plans.values() for r in plan.robots if r != "?"}
        observers |= {
            r for r, reports in self.reports.items() if any(x.sensed and x.step for x in reports)
        }
        return {r: "observer" if r in observers else "actor" for r in sorted(self.robots)}


def _wanted(topic: str) -> bool:
    """A raw channel the pictures read: the map, plan, mission, robots' poses and reports."""
    parts = topic.split("/")
    if parts[0] != "raw":
        return False
    return parts[1:] in (["map"], ["plan"], ["mission"]) or (
        len(parts) == 4 and parts[1] == "robot" and parts[3] in ("pose", "report")
    )


def read_recording(path: Path) -> Recording:
    """The maps, plans, missions, poses and reports of a recording; InputError if there is
    nothing to draw."""
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    out = Recording(path.name)
    items: list[tuple[int, str, bytes]] = []
    topics: dict[int, str] = {}  # channel id: the key under raw/, for the channels wanted
    try:  # linearly, record by record: a cut file gives what comes before the cut
        with path.open("rb") as f:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Channel) and _wanted(record.topic):
                    topics[record.id] = record.topic[len("raw/") :]
                elif isinstance(record, Message) and record.channel_id in topics:
                    items.append((record.log_time, topics[record.channel_id], record.data))
    except BROKEN as err:
        if not topics:
            raise InputError(
                f"{path}: not a readable MCAP file ({str(err) or type(err).__name__})"
            ) from err
        out.cut = True
    items.sort(key=lambda item: item[0])
    maps = MapFollower()  # the known map from its stream: keyframes, and deltas between
    for ns, key, data in items:
        kind = kind_of(key)
        try:
            message = decode(data, kind) if kind is not None else None
        except MessageError:
            message = None
        if message is None:
            out.unreadable += 1
        elif isinstance(message, KnownMap):
            known = maps.take(message)
            if known is not None and message.step not in out.maps:
                out.maps[message.step] = (ns, known)
        elif isinstance(message, Plan):
            out.plans.setdefault(message.step, message)
        elif isinstance(message, Mission):
            out.missions.append((ns, message))
        elif isinstance(message, Pose) and message.robot == key.split("/")[1]:
            out.robots.add(message.robot)
            out.pose_times[message.robot].append(ns)
            out.poses[message.robot].append(message)
        elif isinstance(message, Report) and message.robot == key.split("/")[1]:
            out.robots.add(message.robot)
            out.reports[message.robot].append(message)
    out.unreadable += maps.refused
    if not out.maps:
        raise InputError(f"{path}: no known map (raw/map) in the recording: nothing to draw")
    return out


def scene_at(record: Recording, step: int, roles: dict[str, str]) -> Scene:
    """The picture's content at one of `record.steps()`."""
    steps = record.steps()
    end = record.end()
    if step in record.maps:
        ns, known = record.maps[step]
        plan = record.plans.get(step)
    else:  # the end: the last map, with what the final reports sensed
        assert end is not None and step == end[1].step
        ns = end[0]
        last = max(record.maps)
        known = record.maps[last][1].copy()
        for reports in record.reports.values():
            for report in reports:
                if report.step > last:
                    for r, c, state in report.sensed:
                        if 0 <= r < known.shape[0] and 0 <= c < known.shape[1]:
                            known[r, c] = state
        plan = None
    # the step's own mission message (it follows the map), or the last one before it
    mission = next((m for _, m in reversed(record.missions) if m.step <= step), None)
    goal = next((p.goal for s, p in sorted(record.plans.items(), reverse=True) if s <= step), None)
    robots = []
    trails: dict[str, list[Cell]] = {}
    for robot, role in roles.items():
        times = record.pose_times.get(robot, [])
        at = bisect.bisect_right(times, ns) - 1
        if at < 0:
            continue  # no pose yet
        pose = record.poses[robot][at]
        state = ""
        if mission is not None:
            state = "stuck" if robot in mission.stuck else "lost" if robot in mission.lost else ""
        robots.append(Robot(robot, role, pose.x, pose.y, pose.theta, pose.stale, state))
        if role == "actor":
            first = record.poses[robot][0]
            cells = [cell_at(first.x, first.y)]
            cells += [r.cell for r in record.reports.get(robot, []) if r.step <= step]
            trails[robot] = [c for i, c in enumerate(cells) if i == 0 or c != cells[i - 1]]
    eta = mission.eta if mission is not None else plan.eta if plan is not None else math.nan
    status = mission.status if mission is not None else "?"
    return Scene(
        known=known,
        step=step,
        last_step=steps[-1],
        status=status,
        eta=eta,
        robots=robots,
        frontier=[(r, c) for r, c in np.argwhere(frontier_mask(known)).tolist()],
        paths=[list(p) for p in plan.paths] if plan is not None else [],
        targets=list(plan.targets) if plan is not None else [],
        goal=goal,
        trails=trails,
        actor_distance=mission.actor_distance if mission is not None else -1,
        caption=record.name,
    )


def _notes(record: Recording) -> str:
    notes = []
    if record.cut:
        notes.append("the file was cut: drew what was readable")
    if record.unreadable:
        notes.append(f"{record.unreadable} unreadable messages skipped")
    return f" ({'; '.join(notes)})" if notes else ""


def plot(args: argparse.Namespace) -> int:
    """One step's picture as a PNG (default: the last step; FILE.png)."""
    import cv2

    path = Path(args.file)
    record = read_recording(path)
    steps = record.steps()
    if args.at is None:
        step = steps[-1]
    else:
        if not float(args.at).is_integer():
            raise InputError(f"--at {args.at:g}: plot takes a step, a whole number")
        step = int(args.at)
        if step not in steps:
            if step > steps[-1]:
                raise InputError(
                    f"--at {step}: beyond the recording's last step, {steps[-1]} "
                    f"(steps {steps[0]} to {steps[-1]})"
                )
            raise InputError(f"--at {step}: no map of that step in the recording")
    image = draw(scene_at(record, step, record.roles()))
    out = Path(args.out or path.with_suffix(".png"))
    try:
        written = cv2.imwrite(str(out), image)
    except cv2.error:
        written = False
    if not written:
        raise InputError(f"{out}: cannot write the PNG")
    print(f"{out}: step {step} of {steps[-1]}{_notes(record)}")
    return 0


def video(args: argparse.Namespace) -> int:
    """Every step's picture, one after the other, as an MP4 (FILE.mp4)."""
    import cv2

    started = time.monotonic()
    path = Path(args.file)
    fps = float(getattr(args, "fps", None) or FPS)
    record = read_recording(path)
    steps = record.steps()
    roles = record.roles()
    out = Path(args.out or path.with_suffix(".mp4"))
    first = draw(scene_at(record, steps[0], roles))
    height, width = first.shape[:2]
    writer = cv2.VideoWriter(str(out), cv2.VideoWriter_fourcc(*"mp4v"), fps, (width, height))
    if not writer.isOpened():
        raise InputError(f"{out}: cannot write the video")
    written = 0
    hold = max(1, round(HOLD * fps))
    total = len(steps) + hold - 1
    reported = 0
    try:
        for i, step in enumerate(steps):
            image = first if i == 0 else draw(scene_at(record, step, roles))
            for _ in range(hold if i == len(steps) - 1 else 1):
                writer.write(image)
                written += 1
            percent = 100 * (i + 1) // len(steps)
            if percent // 25 > reported and i + 1 < len(steps):
                reported = percent // 25
                print(f"{out}: {percent} % ({i + 1} of {len(steps)} steps)", file=sys.stderr)
    finally:
        writer.release()
    assert written == total
    if not out.is_file() or out.stat().st_size == 0:
        raise InputError(f"{out}: cannot write the video")
    print(
        f"{out}: {written} frames (steps {steps[0]} to {steps[-1]}), "
        f"{written / fps:.1f} s at {fps:g} fps, made in {time.monotonic() - started:.1f} s"
        f"{_notes(record)}"
    )
    return 0
