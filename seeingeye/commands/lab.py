"""`seeingeye lab check FILE`: a lab's preflight, before anything drives.

    seeingeye lab check launch/lab.toml

One line per check: a mark (✓ passed, ✗ failed, – nothing to check), the check's name, what
it measured and, on a failure, what to do; then a summary. The exit status is 0 when no check
failed, 1 when one did, 2 for a launch file that cannot be read (one line, as every command).

- `<id> <port>`: each robot's serial link answers, through the agents' own `EpuckLink`: the
  firmware's version and the median round trip of a few pings, which on a real e-puck must
  stay under half a control period (its agent sends a command every Tc). All ports are tried
  at once, each within a bound: a dead one cannot hold the others up.
- `calibration`: the worst reprojection error of `[camera_gps] points`, at most 1.5 px.
- `camera rate`: frames grabbed for 1.5 s from the launch file's camera, against 1/Tc.
- `floor grid`: the obstacle grid of the empty-floor frame (every LED off) against the map
  file; the first cells that differ are named.
- `robots seen`: the triplets found with every robot's front LEDs lit, against the team.
- `<id> identity`: each robot lit alone through its link (ring LEDs 0, 1 and 7, as its agent
  lights them for the camera): exactly one triplet appears, in its start cell, and goes dark.

A robot without a `port` is simulated: the check starts the simulated world (`sim.world`, with
the launcher's own command line), whose virtual e-pucks answer on pseudo-terminals, and checks
those links. With `camera = "rendered"` the frames are the simulation's (`sim.frames:rendered`,
rendered from the world's true poses and LED states, which it publishes on the bus), through
the same frame-source protocol as a real camera's. With `camera = "perfect"` there is no camera
to check. It turns every ring LED off first (the empty floor and the binding need them dark)
and leaves them off; no wheel turns.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import os
import signal
import statistics
import tempfile
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from agents.link import EpuckLink, LinkError
from base.bus import Bus
from base.camera import Camera, calibrated
from base.errors import InputError
from base.floor import cell_at
from base.grid import Cell, cell_label
from base.launchfile import LaunchConfig, Robot, load
from base.stopping import leave_on
from camera_gps.detect import THIN_MARGIN, Pose2, floor_seen, sightings
from camera_gps.frames import Captured, FrameSource, configured, open_source
from seeingeye.commands.launch import Commands, Process, free_port, shutdown

PORT_TIMEOUT = 0.5  # seconds a reply is awaited, as `seeingeye epuck` and the agents do
PORT_TRIES = 3  # a command is sent this many times
PORT_BOUND = 2 * PORT_TIMEOUT * PORT_TRIES + 1.0  # a port's whole check, opening included
PINGS = 5  # round trips timed, after the first
RATE_SECONDS = 1.5  # frames grabbed for the camera's rate
SEE_WAIT = 3.0  # seconds for lit (or darkened) LEDs to show in the frames
WORLD_WAIT = 30.0  # seconds for the simulated world to come up
MAX_CALIBRATION = 1.5  # pixels: a marked point the homography misses by more is suspect
FRONT = (0, 1, 7)  # ring LEDs A, B and C: what the camera looks for (SPEC §7)
SHOWN = 5  # cells that differ from the map file, named
MARKS = {True: "✓", False: "✗", None: "–"}

PORT_ADVICE = "is it paired and bound? see docs/lab.md §1"
SIMULATED_ADVICE = "the simulated world serves it: see the world's output above"


@dataclass(frozen=True)
class Result:
    """One check: its name, whether it passed (None: nothing to check), what it measured, and
    on a failure what to do."""

    name: str
    ok: bool | None
    figure: str
    advice: str = ""
    short: str = ""  # the summary's name for it, when not `name`


def line(result: Result) -> str:
    text = f"{MARKS[result.ok]} {result.name}: {result.figure}"
    return text + (f" ({result.advice})" if result.ok is False and result.advice else "")


def summary(results: list[Result]) -> str:
    failed = [r.short or r.name for r in results if r.ok is False]
    checked = sum(r.ok is not None for r in results)
    skipped = len(results) - checked
    rest = f", {skipped} not applicable" if skipped else ""
    if not checked:
        return f"lab check: nothing to check ({skipped} not applicable)"
    if not failed:
        return f"lab check: all {checked} checks passed{rest}"
    return f"lab check: {len(failed)} of {checked} checks failed{rest}: {', '.join(failed)}"


def check(args: argparse.Namespace) -> int:
    """`seeingeye lab check FILE`: every check, printed as it is done; 1 when one failed."""
    config = load(args.file)  # an InputError: one line, status 2
    logging.getLogger("seeingeye.link").setLevel(logging.ERROR)  # failures are check lines
    # before the world starts, so none is left behind; raised only where no lock is cut short
    leave_on(KeyboardInterrupt, (signal.SIGTERM, signal.SIGINT))
    results = run_checks(config, lambda text: print(text, flush=True))
    print(summary(results), flush=True)
    return 1 if any(r.ok is False for r in results) else 0


# --- the setting: the simulated world for robots without a port, the bus ------------------
def simulation(config: LaunchConfig) -> LaunchConfig:
    """The launch file's world on this computer alone: no hosts, router, TLS nor faults."""
    return replace(config, hosts=[], placed={}, router="", routers=1, tls=False, faults=[])


def needs_world(config: LaunchConfig) -> bool:
    simulated = any(not r.port for r in config.robots)
    return config.kind.wheels and (simulated or config.camera == "rendered")


@contextmanager
def setting(config: LaunchConfig, folder: Path, say: Callable[[str], None]) -> Iterator[Bus]:
    """The bus the checks use (the rendered camera's truth comes over it), with the simulated
    world started first when the launch file needs it, ended by its PID on the way out."""
    procs: list[Process] = []
    namespace = f"seeingeye-lab-{uuid.uuid4().hex[:8]}"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    try:
        if needs_world(config):
            sim = simulation(config)
            sim.write_json(folder / "run.json")
            quiet = argparse.Namespace(log_level="warning")
            argv = Commands(sim, quiet, folder, namespace, endpoint, secured=False).world()
            procs.append(Process("world", argv))
        with Bus(namespace, connect=[endpoint] if procs else []) as bus:
            if procs:
                say(await_world(bus, procs[0], config))
            yield bus
    finally:
        shutdown(procs)


def await_world(bus: Bus, world: Process, config: LaunchConfig) -> str:
    """Until the world's token is up (its pseudo-terminals are made before it), it exits, or
    WORLD_WAIT passes; a line saying which."""
    up = threading.Event()
    bus.watch_alive(lambda name, alive: up.set() if name == "world" and alive else None)
    started = time.monotonic()
    while not up.wait(0.1):
        if world.popen.poll() is not None:
            return f"  the simulated world exited with status {world.popen.returncode}"
        if time.monotonic() - started > WORLD_WAIT:
            return f"  the simulated world did not come up within {WORLD_WAIT:g} s"
    served = ", ".join(r.id for r in config.robots if not r.port) or "no robot"
    camera = "; the rendered camera sees them" if config.camera == "rendered" else ""
    return (
        f"  simulated world (pid {world.popen.pid}, up in {time.monotonic() - started:.1f} s): "
        f"virtual e-pucks {served} on pseudo-terminals{camera}"
    )


# --- the checks ---------------------------------------------------------------------------
def run_checks(config: LaunchConfig, say: Callable[[str], None]) -> list[Result]:
    """Every check in turn, each said as it is done."""
    results: list[Result] = []

    def note(result: Result) -> None:
        results.append(result)
        say(line(result))

    links: dict[str, EpuckLink] = {}
    with tempfile.TemporaryDirectory(prefix="seeingeye-lab-") as tmp:
        folder = Path(tmp)
        with setting(config, folder, say) as bus:
            try:
                ports = config.ports(folder)
                for robot in config.robots:
                    if robot.id not in ports:
                        note(Result(robot.id, None, 'simulated, world = "grid": no serial link'))
                named = [(r, ports[r.id]) for r in config.robots if r.id in ports]
                for (robot, _), (result, link) in zip(
                    named, check_ports(named, config.wall_period), strict=True
                ):
                    note(result)
                    if link is not None:
                        links[robot.id] = link
                trouble = darken(links)  # every ring LED off: the empty floor, then one by one
                note(check_calibration(config))
                if config.camera == "perfect":
                    figure = 'camera = "perfect": the world poses the robots, no camera to check'
                    note(Result("camera", None, figure))
                else:
                    camera_checks(config, bus, links, trouble, note)
            finally:
                darken(links)
                for link in links.values():
                    link.close()
    return results


def check_ports(
    robots: list[tuple[Robot, str]], period: float
) -> list[tuple[Result, EpuckLink | None]]:
    """`check_port` for every robot at once, each within PORT_BOUND (a Bluetooth port's open
    can block in the kernel for many seconds): results in the robots' order."""
    done: dict[str, tuple[Result, EpuckLink | None]] = {}

    def work(robot: Robot, device: str) -> None:
        done[robot.id] = check_port(robot, device, period)

    threads = [
        threading.Thread(target=work, args=pair, daemon=True, name=f"port {pair[0].id}")
        for pair in robots
    ]
    for thread in threads:
        thread.start()
    deadline = time.monotonic() + PORT_BOUND
    for thread in threads:
        thread.join(max(0.0, deadline - time.monotonic()))
    out = []
    for robot, device in robots:
        late = Result(
            port_name(robot, device),
            False,
            f"no answer in {PORT_BOUND:g} s",
            PORT_ADVICE,
            f"{robot.id} port",
        )
        out.append(done.get(robot.id, (late, None)))  # still opening: left behind, as dead
    return out


def port_name(robot: Robot, device: str) -> str:
    return f"{robot.id} {device}" + ("" if robot.port else " (simulated)")


def check_port(robot: Robot, device: str, period: float) -> tuple[Result, EpuckLink | None]:
    """The robot's link: opened, its version asked, PINGS round trips timed. A real e-puck's
    median must stay under half the wall-clock control period: its agent sends one command
    and awaits its reply every Tc (a simulated one's pseudo-terminal is only said). The open
    link, when it answered."""
    name, short = port_name(robot, device), f"{robot.id} port"
    advice = PORT_ADVICE if robot.port else SIMULATED_ADVICE
    budget = PORT_TIMEOUT * PORT_TRIES
    if not os.path.exists(device):
        return Result(name, False, "no such device", advice, short), None
    link = EpuckLink(device, timeout=PORT_TIMEOUT, retries=PORT_TRIES)
    if not link.connect(time.monotonic() + budget):
        return Result(name, False, f"cannot open it: {link.last_error}", advice, short), None
    try:
        version = link.version()
        trips = []
        for _ in range(PINGS):
            started = time.perf_counter()
            link.version()
            trips.append(time.perf_counter() - started)
    except LinkError:
        link.close()
        return Result(name, False, f"no answer in {budget:g} s", advice, short), None
    rtt = statistics.median(trips)
    figure = f"{version[2:]}, round trip {1e3 * rtt:.1f} ms (median of {PINGS})"
    if robot.port and rtt > period / 2:
        slow = (
            f"more than half of Tc = {1e3 * period:.0f} ms of wall time: bring the robot "
            "nearer the Bluetooth adapter, or raise control_period / lower speed"
        )
        return Result(name, False, figure, slow, short), link
    return Result(name, True, figure, short=short), link


def light(link: EpuckLink, on: bool) -> None:
    """The front LEDs (A, B, C) on or off, as the agent lights them for the camera."""
    for n in FRONT:
        link.led(n, int(on))


def darken(links: dict[str, EpuckLink]) -> dict[str, str]:
    """Every ring LED off on every link; the robots whose link failed, and why (their link
    is dropped)."""
    trouble = {}
    for robot, link in list(links.items()):
        try:
            link.led(8, 0)
        except LinkError as err:
            trouble[robot] = f"its link failed: {err}"
            link.close()
            del links[robot]
    return trouble


def check_calibration(config: LaunchConfig) -> Result:
    """The marked points' worst reprojection error through the homography fitted to them."""
    setup = config.camera_gps
    if not setup.points:
        if config.camera == "real":
            return Result(
                "calibration",
                False,
                "no [camera_gps] points: the ideal pinhole's geometry is centimetres off a "
                "real camera's mount",
                "mark 4 or more floor points: docs/camera.md#calibration",
            )
        return Result("calibration", None, "no [camera_gps] points: the ideal pinhole's camera")
    try:
        camera, worst = calibrated(
            config.floor, setup.points, height=setup.height, nadir=setup.nadir
        )
    except InputError as err:
        return Result("calibration", False, str(err), "docs/camera.md#calibration")
    errors = [
        math.dist((u, v), tuple(float(p) for p in camera.project(x, y)))
        for u, v, x, y in setup.points
    ]
    index = int(np.argmax(errors))
    _, _, x, y = setup.points[index]
    figure = (
        f"worst reprojection error {worst:.2f} px over {len(setup.points)} points "
        f"(point {index + 1}, at ({x:g}, {y:g}) m; at most {MAX_CALIBRATION:g} px)"
    )
    if worst > MAX_CALIBRATION:
        advice = "re-mark that point, or add more: docs/camera.md#calibration"
        return Result("calibration", False, figure, advice)
    return Result("calibration", True, figure)


@dataclass
class Eye:
    """The launch file's camera and the detector on its frames: the triplets now, or awaited."""

    source: FrameSource
    camera: Camera
    empty: np.ndarray
    pace: float  # seconds between frames of a source that renders on demand; 0: a camera's own
    margins: list[float] = field(default_factory=list)  # the last frame's robots' weakest LEDs

    def seen(self) -> list[Pose2] | None:
        """The robots in the next frame; None when there is no frame."""
        frame = self.source.frame()
        if frame is None or frame.shape != self.empty.shape:
            return None
        found = sightings(frame, self.empty, self.camera)
        self.margins = [margin for _, margin in found]
        return [pose for pose, _ in found]

    def wait_for(
        self, wanted: Callable[[list[Pose2]], bool], within: float
    ) -> tuple[bool, list[Pose2]]:
        """Frames until one's robots are `wanted`, or `within` seconds pass: whether one was,
        and the robots of the last frame."""
        deadline = time.monotonic() + within
        last: list[Pose2] = []
        while True:
            started = time.monotonic()
            seen = self.seen()
            if seen is not None:
                last = seen
                if wanted(seen):
                    return True, seen
            if started >= deadline:
                return False, last
            rest = min(self.pace - (time.monotonic() - started), deadline - time.monotonic())
            time.sleep(max(0.0, rest))


def open_camera(config: LaunchConfig, bus: Bus) -> tuple[FrameSource, Camera]:
    """The launch file's camera as the camera process opens it: a real one (or a video), or
    the simulation's rendered one; SystemExit (one line) when it cannot be opened."""
    camera = config.camera_gps.camera(config.floor)
    spec = "sim.frames:rendered" if config.camera == "rendered" else configured(config)
    return open_source(spec, replace(config, faults=[]), camera, bus), camera


def camera_checks(
    config: LaunchConfig,
    bus: Bus,
    links: dict[str, EpuckLink],
    trouble: dict[str, str],
    note: Callable[[Result], None],
) -> None:
    """The camera's rate, the floor it sees, the robots it sees and each one's identity."""
    advice = "is the camera plugged in, and [camera_gps] source right? docs/lab.md §4"
    try:
        source, camera = open_camera(config, bus)
    except SystemExit as err:
        note(Result("camera rate", False, str(err.code), advice))
        return
    note(check_rate(source, config.wall_period))
    try:
        empty = source.empty()  # every ring LED is off by now
    except SystemExit as err:
        note(Result("floor grid", False, str(err.code), advice))
        return
    if empty.shape != (camera.height_px, camera.width_px):  # a real camera's own size
        camera = camera.sized(empty.shape[1], empty.shape[0])
    note(check_floor(empty, camera, config.truth(), [r.start for r in config.robots]))
    pace = 0.0 if isinstance(source, Captured) else config.wall_period
    eye = Eye(source, camera, empty, pace)
    note(check_seen(eye, config.robots, links, trouble))
    for robot in config.robots:
        why = trouble.get(robot.id, "its port does not answer (above)")
        note(check_identity(eye, robot, links.get(robot.id), why))


def check_rate(source: FrameSource, period: float) -> Result:
    """Frames grabbed for RATE_SECONDS, against the control rate 1/Tc (wall time)."""
    need = 1.0 / period
    frames = misses = 0
    started = time.monotonic()
    while (elapsed := time.monotonic() - started) < RATE_SECONDS and misses < 10:
        if source.frame() is None:
            misses += 1  # ten in a row: a camera that delivers nothing
        else:
            frames, misses = frames + 1, 0
    rate = frames / max(elapsed, 1e-9)
    figure = (
        f"{rate:.1f} frames/s over {elapsed:.1f} s (Tc = {1e3 * period:.0f} ms of wall time "
        f"needs {need:.1f}/s)"
    )
    if rate < need:
        advice = "raise the camera's frame rate (exposure, resolution, its link) or control_period"
        return Result("camera rate", False, figure, advice)
    return Result("camera rate", True, figure)


def check_floor(
    empty: np.ndarray, camera: Camera, truth: np.ndarray, starts: list[Cell] | None = None
) -> Result:
    """The obstacle grid the camera derives from the empty floor (the robots on their start
    cells, which it takes from the map file, as the camera process does), cell by cell against
    the map file; the first cells that differ named."""
    hidden = starts or []
    grid = floor_seen(empty, camera, truth, hidden)
    wrong = np.argwhere(grid != (truth != 0))
    if len(wrong) == 0:
        under = f", {len(set(hidden))} start cells under the robots" if hidden else ""
        figure = (
            f"0 of {truth.size} cells differ from the map file "
            f"({int(grid.sum())} obstacle cells seen{under})"
        )
        return Result("floor grid", True, figure)
    named = ", ".join(
        f"{cell_label((int(r), int(c)))} {'dark' if grid[r, c] else 'free'}"
        for r, c in wrong[:SHOWN]
    )
    more = ", …" if len(wrong) > SHOWN else ""
    figure = f"{len(wrong)} of {truth.size} cells differ from the map file: {named}{more}"
    advice = (
        "the floor, the map file or the calibration is off; every robot lies in a free cell? "
        "docs/camera.md#calibration"
    )
    return Result("floor grid", False, figure, advice)


def check_seen(
    eye: Eye, robots: list[Robot], links: dict[str, EpuckLink], trouble: dict[str, str]
) -> Result:
    """Every robot's front LEDs lit at once: as many triplets as robots?"""
    lit, unlit = [], []
    try:
        for robot in robots:
            link = links.get(robot.id)
            try:
                if link is None:
                    raise LinkError(trouble.get(robot.id, "no link"))
                light(link, True)
                lit.append(robot.id)
            except LinkError:
                unlit.append(robot.id)
        _, seen = eye.wait_for(lambda s: len(s) == len(lit), SEE_WAIT)
    finally:
        for robot in lit:
            with contextlib.suppress(LinkError):  # its identity check says so
                light(links[robot], False)
    figure = f"{len(seen)} triplets with the front LEDs of {len(lit)} of {len(robots)} robots lit"
    if unlit:
        figure += f" ({', '.join(unlit)}: no link)"
    if len(seen) != len(robots):
        if len(seen) > len(lit):
            advice = "a reflection looks like a robot: cover it"
        elif unlit and len(seen) == len(lit):
            advice = "every robot it could light was seen: mend the ports above"
        else:
            advice = "is every robot in view, its front LEDs unblocked? docs/lab.md §4"
        return Result("robots seen", False, figure, advice)
    return Result("robots seen", True, figure)


def check_identity(eye: Eye, robot: Robot, link: EpuckLink | None, why: str) -> Result:
    """The robot lit alone: exactly one triplet appears, in its start cell, and goes dark
    again. `why`: what to say when it has no link."""
    name = f"{robot.id} identity"
    if link is None:
        return Result(name, False, f"its LEDs cannot be lit: {why}", PORT_ADVICE)
    dark, before = eye.wait_for(lambda s: not s, SEE_WAIT)
    if not dark:
        return Result(
            name,
            False,
            f"{len(before)} triplets lit before {robot.id} was asked",
            "every ring LED off (seeingeye epuck --port … leds --ring off); a reflection?",
        )
    try:
        light(link, True)
        one, seen = eye.wait_for(lambda s: len(s) == 1, SEE_WAIT)
        margin = eye.margins[0] if one else 0.0
        light(link, False)
    except LinkError as err:
        return Result(name, False, f"its link failed: {err}", PORT_ADVICE)
    if not one:
        return Result(
            name,
            False,
            f"{len(seen)} triplets appeared within {SEE_WAIT:g} s of lighting it, not one",
            "is it in view, its front LEDs unblocked, its port its own? docs/lab.md §4",
        )
    x, y, theta = seen[0]
    gone, after = eye.wait_for(lambda s: not s, SEE_WAIT)
    at = (
        f"lit alone at ({x:.3f}, {y:.3f}) m, heading {math.degrees(theta):.0f}°, "
        f"LED margin ×{margin:.1f}"
    )
    if not gone:
        return Result(
            name,
            False,
            f"{at}, but {len(after)} triplets still lit {SEE_WAIT:g} s after darkening it",
            "its LEDs did not go off: is its port another robot's?",
        )
    cell = cell_at(x, y)
    if cell != robot.start:
        return Result(
            name,
            False,
            f"{at}, in {cell_label(cell)}, not its start {cell_label(robot.start)}",
            "put it at the centre of its start cell (docs/lab.md, the checklist)",
        )
    if margin < THIN_MARGIN:
        return Result(
            name,
            False,
            f"{at}: its weakest LED barely passes the detector (×{THIN_MARGIN:g} needed)",
            "raise the camera's exposure or gain, or dim the room (docs/camera.md)",
        )
    return Result(name, True, f"{at}, in its start cell {cell_label(cell)}, and dark again")
