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
from base.bus import Bus, watch_end
from base.camera import LED_HEIGHT, Camera
from base.epuck import V_MAX
from base.launchfile import LaunchConfig
from base.logs import logger
from base.mapfile import format_map
from base.messages import Frame, Leds, Pose, WorldMap, encode
from base.stopping import leave_on
from camera_gps.detect import Pose2, associate, find_leds, obstacle_grid, poses
from camera_gps.frames import FrameSource, Truthful, configured, open_source

log = logger("camera")
BIND_TIMEOUT = 5.0  # wall seconds to see a robot light up (agents wait 30 s for a pose)
FRAME_EVERY = 1.0  # wall seconds between the frames kept for the record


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


class Tracker:
    """Robots' tracks: bound by identity at start-up, then kept by optimal association."""

    CONFIRM = 3  # frames a newly lit triplet must hold still before it is bound

    def __init__(self, period: float) -> None:
        self.tracks: dict[str, Pose2] = {}
        self.unseen: dict[str, float] = {}  # wall seconds since last seen
        self.period = period
        self._before: list[Pose2] = []  # triplets lit before the current robot was asked
        self._candidate: list[Pose2] = []  # the new triplet, frame after frame

    def _new(self, found: list[Pose2]) -> list[Pose2]:
        taken = [*self.tracks.values(), *self._before]
        return [p for p in found if all(math.dist(p[:2], t[:2]) > 0.05 for t in taken)]

    def start_binding(self, found: list[Pose2]) -> None:
        """What is lit before a robot is asked to light up is not that robot."""
        self._before = self._new(found)
        self._candidate = []

    def bind(self, robot: str, found: list[Pose2]) -> bool:
        """Bind `robot` to the one triplet that appeared since it was asked to light up and
        has stayed put for `CONFIRM` frames; True once bound."""
        new = self._new(found)
        if len(new) != 1:
            self._candidate = []  # none yet, or more than one new light: wait for a clear view
            return False
        if self._candidate and math.dist(self._candidate[-1][:2], new[0][:2]) > 0.01:
            self._candidate = []
        self._candidate.append(new[0])
        if len(self._candidate) < self.CONFIRM:
            return False
        self.tracks[robot] = new[0]
        self.unseen[robot] = 0.0
        self._before, self._candidate = [], []
        return True

    def update(self, found: list[Pose2], speed: float, dt: float | None = None) -> dict[str, bool]:
        """Move the tracks to this frame's triplets (`dt` wall seconds after the last);
        robot → seen. Each track's gate is how far its robot can have gone since it was last
        seen, at the e-puck's top speed: one lost track never widens another's."""
        dt = self.period if dt is None else dt
        robots = list(self.tracks)
        seen = dict.fromkeys(robots, False)
        gates = [0.02 + V_MAX * (self.unseen[r] + dt) * speed for r in robots]
        pairs = associate([self.tracks[r] for r in robots], found, gates)
        for index, match in pairs.items():
            robot = robots[index]
            self.tracks[robot] = found[match]
            seen[robot] = True
        for robot, ok in seen.items():
            self.unseen[robot] = 0.0 if ok else self.unseen[robot] + dt
        return seen


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m camera_gps")
    parser.add_argument("--config", required=True)
    parser.add_argument("--namespace", required=True)
    parser.add_argument("--connect", required=True)
    parser.add_argument(
        "--listen",
        default="tcp/127.0.0.1:0",
        help="where this process listens (its host's address)",
    )
    parser.add_argument("--security", help="the run's security file: TLS and access rules")
    parser.add_argument("--client", action="store_true", help="a client of the router at --connect")
    parser.add_argument(
        "--frames",
        help="device:N, video:PATH or MODULE:FACTORY (default: the launch file's real camera)",
    )
    logs.add_argument(parser)
    return parser.parse_args(argv)


def floor_map(empty: np.ndarray, camera: Camera, truth: np.ndarray) -> list[str]:
    """The map as the empty-floor frame shows it, said against the map file."""
    grid = obstacle_grid(empty, camera, truth.shape)
    wrong = int(np.count_nonzero(grid != (truth != 0)))
    log.info(
        "empty floor: %d obstacle cells found, %d differ from the map file", int(grid.sum()), wrong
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
        if frame is None or frame.shape != self.empty.shape:
            return []
        return poses(frame, self.empty, self.camera)


def track(
    bus: Bus,
    source: FrameSource,
    tracker: Tracker,
    seeing: Seeing,
    speed: float,
    ended: threading.Event,
) -> Figures:
    """Every Tc until the mission ends: a frame, its triplets, the tracks moved, the poses out."""
    figures = Figures()
    next_frame = 0.0
    last = time.monotonic()
    while not ended.is_set():
        started = time.monotonic()
        stamp = time.time()  # the grab's time: the agents carry poses forward from it
        frame = seeing.checked(source.frame())
        seen = tracker.update(seeing.poses(frame), speed, started - last)
        last = started
        if frame is not None and started >= next_frame:  # for the record, once a second
            next_frame = started + FRAME_EVERY
            record = snapshot(frame, seeing.empty, seeing.camera, tracker, seen, stamp)
            bus.publish("camera/frame", record)
        for robot, (x, y, theta) in tracker.tracks.items():
            pose = Pose(robot, x, y, theta, stamp, stale=not seen[robot])
            bus.publish(f"robot/{robot}/pose", pose, block=False)
            if seen[robot] and isinstance(source, Truthful):
                figures.identity(robot, source.nearest(x, y))
        figures.add(time.monotonic() - started, tracker.period, frame is not None, seen)
        time.sleep(max(0.0, tracker.period - (time.monotonic() - started)))
    return figures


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
    with Bus.of_process(args, "camera") as bus:
        logging.getLogger().addHandler(bus.log_handler("camera"))
        source = open_source(args.frames or configured(config), config, camera, bus)
        empty = source.empty()
        if empty.shape != (camera.height_px, camera.width_px):  # a real camera's own size
            camera = camera.sized(empty.shape[1], empty.shape[0])  # a homography is kept
        reply = encode(WorldMap(floor_map(empty, camera, config.truth())))
        # the radar's and the world's map: what the camera saw
        bus.serve("world/map", lambda query: query.reply(bus.key("world/map"), reply))
        tracker = Tracker(config.wall_period)
        seeing = Seeing(camera, empty)
        ended = threading.Event()
        watch_end(bus, ended)
        bind(bus, source, tracker, [r.id for r in config.robots], seeing, ended)
        bus.token("camera")
        log.info("%s", track(bus, source, tracker, seeing, config.speed, ended))
    return 0


@dataclass
class Figures:
    """What the camera did over a run: frames, how long each took from the grab to its poses
    on the bus, how many overran Tc, and each robot's share of frames it was seen in."""

    latency: list[float] = field(default_factory=list)  # wall seconds, grab → poses published
    missed: int = 0
    overran: int = 0
    seen: Counter[str] = field(default_factory=Counter)
    checked: int = 0  # rendered frames: poses compared with the truth
    mistaken: int = 0  # of which nearer another robot than their own

    def identity(self, robot: str, nearest: str | None) -> None:
        if nearest is not None:
            self.checked += 1
            self.mistaken += nearest != robot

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
            + (
                f"; identity: {self.checked} poses checked against the truth, "
                f"{self.mistaken} nearer another robot"
                if self.checked
                else ""
            )
        )
