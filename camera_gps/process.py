"""The camera GPS process: frames in, every robot's pose out on `robot/<id>/pose` (SPEC §7).

    python -m camera_gps --config run.json --namespace NS --connect EP [--device N | --video F]

Frames come from a real camera or video (`--device`, `--video`: OpenCV's VideoCapture) or,
by default, are rendered (`sim.camera`) from the simulated world's true poses and LED states
(`robot/<id>/truth`). At start-up it takes the empty-floor frame (every LED dark), derives
the obstacle grid from it, says how it compares with the map file and serves it as the map
(`world/map`: the agents' simulated radar reads it); then it binds each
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
import zenoh

from base import logs
from base.bus import Bus, watch_end
from base.camera import LED_HEIGHT, Camera
from base.epuck import V_MAX
from base.launchfile import LaunchConfig
from base.logs import logger
from base.mapfile import format_map
from base.messages import Frame, Leds, Mission, Pose, WorldMap, encode
from base.stopping import leave_on
from camera_gps.detect import Pose2, associate, find_leds, obstacle_grid, poses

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


class Rendered:
    """Frames rendered from the world's true poses: the simulation's camera. A `blind` fault
    makes it deliver nothing for a few steps, as an unplugged camera would."""

    def __init__(self, camera: Camera, truth: np.ndarray, seed: int = 0) -> None:
        from sim.camera import Renderer

        self.renderer = Renderer(camera, truth, seed=seed)
        self.truths: dict[str, Pose] = {}
        self.lock = threading.Lock()
        self.blind: list[tuple[int, int]] = []  # (from step, to step) without frames
        self.step = 0

    def on_mission(self, _key: str, mission: Mission) -> None:
        self.step = mission.step + 1  # the step being carried out

    def on_truth(self, _key: str, pose: Pose) -> None:
        with self.lock:
            self.truths[pose.robot] = pose

    def empty(self) -> np.ndarray:
        return self.renderer.empty()

    def nearest(self, x: float, y: float) -> str | None:
        """The robot truly nearest (x, y): the simulation checks every pose's identity."""
        with self.lock:
            if not self.truths:
                return None
            return min(self.truths.values(), key=lambda p: math.dist((p.x, p.y), (x, y))).robot

    def frame(self) -> np.ndarray | None:
        from sim.camera import Seen

        if any(start <= self.step < end for start, end in self.blind):
            return None

        with self.lock:
            seen = [
                Seen(p.x, p.y, p.theta, (bool(p.leds & 1), bool(p.leds & 2), bool(p.leds & 128)))
                for p in self.truths.values()
            ]
        return self.renderer.frame(seen)


class Captured:
    """Frames from a real camera or a video file, in grayscale."""

    def __init__(self, source: int | str) -> None:
        import cv2

        self.capture = cv2.VideoCapture(source)
        if not self.capture.isOpened():
            raise SystemExit(f"camera: cannot open {source!r}")

    def frame(self) -> np.ndarray | None:
        import cv2

        ok, image = self.capture.read()
        if not ok or image is None:
            return None
        if image.ndim == 3 and image.shape[2] == 1:
            image = image[:, :, 0]
        elif image.ndim == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        if image.dtype != np.uint8:  # 16-bit sensors: to 8 bits, as the pipeline expects
            image = cv2.convertScaleAbs(image, alpha=255.0 / max(1.0, float(image.max())))
        return image

    def empty(self) -> np.ndarray:
        image = self.frame()
        if image is None:
            raise SystemExit("camera: no first frame for the empty floor")
        return image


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


def main(argv: list[str] | None = None) -> int:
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
    parser.add_argument("--device", type=int, help="a camera's index (OpenCV VideoCapture)")
    parser.add_argument("--video", help="a video file instead of a camera")
    logs.add_argument(parser)
    args = parser.parse_args(argv)
    logs.setup("camera", args.log_level)
    leave_on(lambda: SystemExit(0))
    config = LaunchConfig.read_json(args.config)
    truth = config.truth()
    setup = config.camera_gps
    camera = setup.camera(config.floor)
    if setup.points:
        log.info("pixels to floor: a homography fitted to %d marked points", len(setup.points))
    period = config.wall_period
    with Bus.of_process(args, "camera") as bus:
        logging.getLogger().addHandler(bus.log_handler("camera"))
        if args.device is not None or args.video:
            source: Rendered | Captured = Captured(
                args.device if args.video is None else args.video
            )
        elif config.camera == "real":
            source = Captured(setup.source)
        else:
            source = Rendered(camera, truth)
            bus.subscribe("robot/*/truth", Pose, source.on_truth)
            bus.subscribe("mission", Mission, source.on_mission)
            source.blind = [(f.at_step, f.at_step + f.blind) for f in config.faults if f.blind]
        empty = source.empty()
        if empty.shape != (camera.height_px, camera.width_px):  # a real camera's own size
            camera = camera.sized(empty.shape[1], empty.shape[0])  # a homography is kept
        grid = obstacle_grid(empty, camera, truth.shape)
        wrong = int(np.count_nonzero(grid != (truth != 0)))
        log.info(
            "empty floor: %d obstacle cells found, %d differ from the map file",
            int(grid.sum()),
            wrong,
        )
        rows = format_map(grid)

        def serve(query: zenoh.Query) -> None:  # the radar's and the world's map: what we saw
            query.reply(bus.key("world/map"), encode(WorldMap(rows)))

        bus.serve("world/map", serve)
        tracker = Tracker(period)
        ended = threading.Event()
        watch_end(bus, ended)
        for robot in config.robots:  # identity: one robot lights up at a time
            deadline = time.monotonic() + BIND_TIMEOUT
            frame = source.frame()
            tracker.start_binding(poses(frame, empty, camera) if frame is not None else [])
            while not ended.is_set() and time.monotonic() < deadline:
                bus.publish(f"robot/{robot.id}/leds", Leds(robot.id, True))
                time.sleep(period)
                frame = source.frame()
                if frame is not None and tracker.bind(robot.id, poses(frame, empty, camera)):
                    log.info(
                        "%s is the robot at (%.3f, %.3f) m", robot.id, *tracker.tracks[robot.id][:2]
                    )
                    break
            else:
                log.error("%s never lit up: it gets no pose", robot.id)
        bus.token("camera")
        lost_frames = bad = 0
        figures = Figures()
        next_frame = 0.0
        last = time.monotonic()
        while not ended.is_set():
            started = time.monotonic()
            stamp = time.time()  # the grab's time: the agents carry poses forward from it
            frame = source.frame()
            if frame is not None and frame.shape != empty.shape:
                bad += 1
                if bad == 1:
                    log.warning(
                        "a %s frame, not %s like the empty floor: skipped", frame.shape, empty.shape
                    )
                frame = None
            if frame is None:
                lost_frames += 1
                if lost_frames == 1:
                    log.warning("the camera delivers no frames: every pose is stale")
                found: list[Pose2] = []
            else:
                if lost_frames:
                    log.info("frames again after %d missed", lost_frames)
                lost_frames = 0
                found = poses(frame, empty, camera)
            seen = tracker.update(found, config.speed, started - last)
            last = started
            if frame is not None and started >= next_frame:  # for the record, once a second
                next_frame = started + FRAME_EVERY
                bus.publish("camera/frame", snapshot(frame, empty, camera, tracker, seen, stamp))
            for robot, (x, y, theta) in tracker.tracks.items():
                pose = Pose(robot, x, y, theta, stamp, stale=not seen[robot])
                bus.publish(f"robot/{robot}/pose", pose, block=False)
                if seen[robot] and isinstance(source, Rendered):
                    figures.identity(robot, source.nearest(x, y))
            figures.add(time.monotonic() - started, period, frame is not None, seen)
            time.sleep(max(0.0, period - (time.monotonic() - started)))
        log.info("%s", figures)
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
