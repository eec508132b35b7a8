"""The camera GPS process: frames in, every robot's pose out on `robot/<id>/pose` (SPEC §7).

    python -m camera_gps --config run.json --namespace NS --connect EP [--frames NAME]

Frames come from a frame source (`camera_gps.frames`: a camera, a video, or the simulation's
rendered camera, which the launcher names). At start-up it takes the empty-floor frame (every
LED dark), derives the obstacle grid from it, says how it compares with the map file and
serves it as the map (`world/map`: the agents' simulated radar reads it); then it binds each
robot to a track by asking that robot's agent to light its front LEDs (`robot/<id>/leds`),
one robot at a time, and taking the triplet that appears. Every Tc it finds the triplets,
associates them with the tracks optimally, and publishes each robot's pose, marked stale
when the robot was not seen (its agent then holds the robot).
"""

from __future__ import annotations

import argparse
import logging
import math
import statistics
import threading
import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from base import logs
from base.bus import Bus, bus_arguments, watch_end
from base.camera import Camera
from base.epuck import LED_HEIGHT
from base.floor import CELL
from base.grid import Cell
from base.launchfile import LaunchConfig
from base.logs import logger
from base.mapfile import format_map
from base.messages import Frame, Leds, Pose, WorldMap, encode
from base.stopping import leave_on
from camera_gps.checkpoint import Checkpoint, Saved
from camera_gps.detect import THIN_MARGIN, Pose2, find_leds, floor_seen, sightings
from camera_gps.frames import FrameSource, Truthful, configured, open_source
from camera_gps.tracks import Tracker

log = logger("camera")
BIND_TIMEOUT = 5.0  # wall seconds to see a robot light up (agents wait 30 s for a pose)
FRAME_EVERY = 1.0  # wall seconds between the frames kept for the record
SAVE_EVERY = 0.05  # wall seconds between the tracks written for a camera started again
TAKE_UP = 1.0  # wall seconds a camera started again looks for the robots where they were


def snapshot(
    frame: np.ndarray,
    empty: np.ndarray,
    camera: Camera,
    tracker: Tracker,
    seen: dict[str, bool],
    stamp: float,
) -> Frame:
    """Half-size JPEG of the frame, with the LED spots found in it and each track's centre
    (LEDs' height: where the camera sees the robot's top) in the half-size pixels."""
    import cv2

    small = cv2.resize(frame, (frame.shape[1] // 2, frame.shape[0] // 2))
    ok, jpeg = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, 70])
    leds = [(float(u) / 2, float(v) / 2) for u, v in find_leds(frame, empty)]
    robots = list(tracker.tracks)
    centres = []
    for robot in robots:
        x, y, _theta = tracker.tracks[robot]
        u, v = camera.project(x, y, LED_HEIGHT)
        centres.append((float(u) / 2, float(v) / 2))
    return Frame(
        stamp,
        small.shape[1],
        small.shape[0],
        "jpeg",
        jpeg.tobytes() if ok else b"",
        leds,
        robots,
        centres,
        [seen.get(r, False) for r in robots],
    )


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m camera_gps")
    bus_arguments(parser)
    parser.add_argument(
        "--checkpoint", help="the floor and tracks, for a camera started again (the launcher's)"
    )
    parser.add_argument(
        "--frames",
        help="device:N, video:PATH or MODULE:FACTORY (default: the launch file's real camera)",
    )
    logs.add_argument(parser)
    return parser.parse_args(argv)


def floor_map(
    empty: np.ndarray, camera: Camera, truth: np.ndarray, starts: list[Cell]
) -> list[str]:
    """The map as the empty-floor frame shows it, said against the map file; the robots'
    start cells, where their bodies hide the floor, as the map file says."""
    grid = floor_seen(empty, camera, truth, starts)
    wrong = int(np.count_nonzero(grid != (truth != 0)))
    log.info(
        "empty floor: %d obstacle cells found, %d differ from the map file (the %d start "
        "cells, under the robots, taken from it)",
        int(grid.sum()),
        wrong,
        len(set(starts)),
    )
    return format_map(grid)


def bind(
    bus: Bus,
    source: FrameSource,
    tracker: Tracker,
    robots: list[str],
    seeing: Seeing,
    ended: threading.Event,
) -> None:
    """Each robot's identity: it lights up, alone, and the triplet that appears is its track."""
    for robot in robots:
        deadline = time.monotonic() + BIND_TIMEOUT
        frame = source.frame()
        tracker.start_binding(seeing.poses(frame))
        while not ended.is_set() and time.monotonic() < deadline:
            bus.publish(f"robot/{robot}/leds", Leds(robot, True))
            time.sleep(tracker.period)
            if tracker.bind(robot, seeing.poses(source.frame())):
                log.info("%s is the robot at (%.3f, %.3f) m", robot, *tracker.tracks[robot][:2])
                break
        else:
            log.error("%s never lit up: it gets no pose", robot)


@dataclass
class Seeing:
    """The camera's model and its empty floor: frames to poses, and bad frames counted."""

    camera: Camera
    empty: np.ndarray
    lost: int = 0  # frames missed in a row
    bad: int = 0  # frames of the wrong size
    margins: list[float] = field(default_factory=list)  # the last frame's sightings'

    def checked(self, frame: np.ndarray | None) -> np.ndarray | None:
        """The frame, or None (said once) when it is missing or not the empty floor's size."""
        if frame is not None and frame.shape != self.empty.shape:
            self.bad += 1
            if self.bad == 1:
                log.warning(
                    "a %s frame, not %s like the empty floor: skipped",
                    frame.shape,
                    self.empty.shape,
                )
            frame = None
        if frame is None:
            self.lost += 1
            if self.lost == 1:
                log.warning("the camera delivers no frames: every pose is stale")
        elif self.lost:
            log.info("frames again after %d missed", self.lost)
            self.lost = 0
        return frame

    def poses(self, frame: np.ndarray | None) -> list[Pose2]:
        """The robots seen in `frame`; their weakest LEDs' margins are kept in `margins`."""
        if frame is None or frame.shape != self.empty.shape:
            self.margins = []
            return []
        seen = sightings(frame, self.empty, self.camera)
        self.margins = [margin for _, margin in seen]
        return [pose for pose, _ in seen]

    def margin_of(self, seen: list[Pose2], x: float, y: float) -> float | None:
        """The margin of the sighting among `seen` (the last frame's) at a track's pose."""
        if not seen:
            return None
        near = min(range(len(seen)), key=lambda i: math.dist(seen[i][:2], (x, y)))
        return self.margins[near]


def track(
    bus: Bus,
    source: FrameSource,
    tracker: Tracker,
    seeing: Seeing,
    speed: float,
    ended: threading.Event,
    checkpoint: Checkpoint | None = None,
) -> Figures:
    """Every Tc until the mission ends: a frame, its triplets, the tracks moved, the poses out
    (and, every `SAVE_EVERY`, the tracks to the checkpoint)."""
    figures = Figures()
    next_frame = next_save = 0.0
    last = time.monotonic()
    while not ended.is_set():
        started = time.monotonic()
        stamp = time.time()  # the grab's time: the agents carry poses forward from it
        frame = seeing.checked(source.frame())
        found = seeing.poses(frame)
        seen = tracker.update(found, speed, started - last)
        last = started
        if frame is not None and started >= next_frame:  # for the record, once a second
            next_frame = started + FRAME_EVERY
            record = snapshot(frame, seeing.empty, seeing.camera, tracker, seen, stamp)
            bus.publish("camera/frame", record)
        for robot, (x, y, theta) in tracker.tracks.items():
            pose = Pose(robot, x, y, theta, stamp, stale=not seen[robot])
            bus.publish(f"robot/{robot}/pose", pose, block=False)
            if seen[robot]:
                figures.margin(robot, seeing.margin_of(found, x, y))
                if isinstance(source, Truthful):
                    figures.identity(robot, source.nearest(x, y))
        if checkpoint is not None and started >= next_save:
            next_save = started + SAVE_EVERY
            checkpoint.save({r: p for r, p in tracker.tracks.items() if seen[r]})
        figures.add(time.monotonic() - started, tracker.period, frame is not None, seen)
        time.sleep(max(0.0, tracker.period - (time.monotonic() - started)))
    return figures


def take_up(
    source: FrameSource, tracker: Tracker, seeing: Seeing, saved: Saved, ended: threading.Event
) -> list[str]:
    """A camera started again: the robots found within a cell of their last saved pose, over a
    few frames, are tracked again at once; the others (returned) must light up."""
    deadline = time.monotonic() + TAKE_UP
    placed: set[str] = set()
    while not ended.is_set() and len(placed) < len(saved.tracks) and time.monotonic() < deadline:
        placed.update(tracker.resume(saved.tracks, seeing.poses(source.frame()), CELL))
        time.sleep(tracker.period)
    late = (time.time() - saved.stamp) * 1e3
    log.info(
        "taken up from the last poses (%.0f ms old): %s; to light up: %s",
        late,
        ", ".join(sorted(placed)) or "none",
        ", ".join(r for r in saved.tracks if r not in placed) or "none",
    )
    return [r for r in saved.tracks if r not in placed]


def main(argv: list[str] | None = None) -> int:
    args = _arguments(argv)
    logs.setup("camera", args.log_level)
    leave_on(lambda: SystemExit(0))
    config = LaunchConfig.read_json(args.config)
    camera = config.camera_gps.camera(config.floor)
    if config.camera_gps.points:
        log.info(
            "pixels to floor: a homography fitted to %d marked points",
            len(config.camera_gps.points),
        )
    if args.frames is None and config.camera != "real":
        raise SystemExit(
            f"camera: the launch file's camera is {config.camera!r}: name the frames with --frames"
        )
    checkpoint = Checkpoint(args.checkpoint) if args.checkpoint else None
    saved = checkpoint.load() if checkpoint is not None else None
    with Bus.of_process(args, "camera") as bus:
        logging.getLogger().addHandler(bus.log_handler("camera"))
        source = open_source(args.frames or configured(config), config, camera, bus)
        empty = saved.empty if saved is not None else source.empty()
        if empty.shape != (camera.height_px, camera.width_px):  # a real camera's own size
            camera = camera.sized(empty.shape[1], empty.shape[0])  # a homography is kept
        rows = (
            saved.rows
            if saved is not None
            else floor_map(empty, camera, config.truth(), [r.start for r in config.robots])
        )
        if checkpoint is not None and saved is None:
            checkpoint.start(empty, rows)
        reply = encode(WorldMap(rows))
        # the radar's and the world's map: what the camera saw
        bus.serve("world/map", lambda query: query.reply(bus.key("world/map"), reply))
        tracker = Tracker(config.wall_period)
        seeing = Seeing(camera, empty)
        ended = threading.Event()
        watch_end(bus, ended)
        robots = [r.id for r in config.robots]
        if saved is not None:
            robots = take_up(source, tracker, seeing, saved, ended)
        bind(bus, source, tracker, robots, seeing, ended)
        bus.token("camera")
        log.info("%s", track(bus, source, tracker, seeing, config.speed, ended, checkpoint))
    return 0


@dataclass
class Figures:
    """What the camera did over a run: frames, how long each took from the grab to its poses
    on the bus, how many overran Tc, and each robot's share of frames it was seen in."""

    latency: list[float] = field(default_factory=list)  # wall seconds, grab → poses published
    missed: int = 0
    overran: int = 0
    seen: Counter[str] = field(default_factory=Counter)
    margins: dict[str, list[float]] = field(default_factory=dict)  # each frame's weakest LED
    checked: int = 0  # rendered frames: poses compared with the truth
    mistaken: int = 0  # of which nearer another robot than their own

    def identity(self, robot: str, nearest: str | None) -> None:
        if nearest is not None:
            self.checked += 1
            self.mistaken += nearest != robot

    def margin(self, robot: str, margin: float | None) -> None:
        if margin is not None:
            self.margins.setdefault(robot, []).append(margin)

    def add(self, took: float, period: float, grabbed: bool, seen: dict[str, bool]) -> None:
        if not grabbed:
            self.missed += 1
            return
        self.latency.append(took)
        self.overran += took > period
        self.seen.update(r for r, ok in seen.items() if ok)

    def __str__(self) -> str:
        frames = len(self.latency)
        if not frames:
            return f"no frames processed ({self.missed} missed)"
        ms = sorted(1e3 * t for t in self.latency)
        p99 = ms[min(frames - 1, int(0.99 * frames))]
        share = ", ".join(f"{r} {100 * n / frames:.1f} %" for r, n in sorted(self.seen.items()))
        return (
            f"{frames} frames ({self.missed} missed, {self.overran} over Tc), grab → poses "
            f"published median {statistics.median(ms):.1f} ms, p99 {p99:.1f} ms; "
            f"seen in: {share or 'none'}"
            + (f"; {self.said_margins()}" if self.margins else "")
            + (
                f"; identity: {self.checked} poses checked against the truth, "
                f"{self.mistaken} nearer another robot"
                if self.checked
                else ""
            )
        )

    def said_margins(self) -> str:
        """Each robot's LED margin, the median and least of its weakest LED's over the frames
        it was seen in, and a word when the median is thin."""
        said = ", ".join(
            f"{r} ×{statistics.median(m):.1f} (least ×{min(m):.1f})"
            for r, m in sorted(self.margins.items())
        )
        thin = sorted(r for r, m in self.margins.items() if statistics.median(m) < THIN_MARGIN)
        advice = (
            f" — thin for {', '.join(thin)}: raise the exposure or the LEDs' brightness"
            if thin
            else ""
        )
        return f"LED margin (response over threshold): {said}{advice}"
