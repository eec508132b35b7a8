"""Launch files: a mission in TOML, checked once into a typed LaunchConfig every process reads.

    map = "../maps/navlab.txt"        # relative to the launch file; or a map_server .yaml
    cell = 0.1                        # a .yaml map: metres of it per cell of ours (0.1)
    history = 15.0                    # wall seconds of what it sent each publisher keeps,
                                      # for a recorder that missed it (0: none)
    goal = [9, 15]                    # ⟨k, j⟩, 1-based; leave out for pure exploration
    algorithm = "C"                   # C, NC, EB (the paper's), CP (ours), or a plug-in,
                                      # "module:attribute" (coordinator/algorithm.py)
    alpha = 30.0
    penalty = 1.0                     # EB's potential added per visit
    actor = "MA"                      # MA, NMA (the paper's) or OA (ours)
    method = "auto"                   # the path planner (coordinator/planning.py)
    give_way = true                   # the actor and idle observers step off each other's way
    escape = true                     # a cycle of C / NC's plan: EB until a new cell (default)
    step_time = 6.0                   # T, seconds of world time per step
    speed = 30.0                      # world time runs this many times faster than the wall
    max_steps = 1000
    report_timeout = 2.0              # wall seconds a step waits for reports beyond 3 T
    control_period = 0.2              # Tc, world seconds
    world = "physics"                 # or "grid": cell hops, no wheels
    pose_noise = 0.002                # metres, ± per axis of the camera's poses
    slip = 0.0                        # share of each wheel step lost
    speed_noise = 0.0                 # relative σ of the wheel speeds
    coordination = "coordinator"      # or "auction": no coordinator, the observers bid
    auction_faults = 0.0              # tests: the share of auction states each peer drops
    camera = "perfect"                # the world's poses; "rendered" or "real": camera_gps
    [[host]]                          # several computers (leave out: all on this one)
    name = "lab1"
    address = "10.0.0.1"              # its processes listen here
    run = ["ssh", "lab1"]             # how the launcher starts a process there (default: here)
    runs = ["world", "coordinator", "recorder"]   # and [[robot]] host = "lab1" for agents
    [coordinator]
    restart = true                    # a coordinator that dies is started again (the default)
    [recorder]
    restart = true                    # a recorder that dies records on into run.part2.mcap …
    [agent]
    restart = true                    # auction mode: an observer's agent that dies comes back in
    [security]                        # who may say what on the bus (leave out: plain TCP)
    tls = true                        # Zenoh over TLS only, every process with its certificate
    certs = "../certs"                # made by `seeingeye certs`; default: fresh ones per run
    acl = true                        # the access rules of base/security.py (the default)
    [router]                          # meet through a Zenoh router, not the world's listener
    endpoint = "tcp/10.0.0.1:7447"    # one already running (zenohd), or a list of them; leave
                                      # out to have the launcher start `seeingeye router` on
    count = 2                         # the world's host, or this many, linked to each other
    [link]                            # the virtual e-pucks' Bluetooth links' faults (sim.radio),
    latency = 0.02                    # world seconds one way, ± jitter; loss and corruption a
    outage = 1.5                      # byte; outages of `outage` s every `outage_every` s on
                                      # average; an empty table: a loaded piconet's defaults
    [ros2]                            # a live bridge to ROS 2 over rmw_zenoh (leave out: none)
    connect = "tcp/127.0.0.1:7447"    # rmw_zenoh's router (the default)
    domain = 0                        # ROS_DOMAIN_ID (the default)
    [camera_gps]                      # the camera's geometry and source (all optional)
    source = 0                        # "real": a VideoCapture index or a video file
    height = 2.5                      # H, metres of the lens above the floor
    nadir = [1.0, 1.35]               # N, the floor point under the lens; default its centre
    points = [[u, v, x, y], ...]      # ≥ 4 marked floor points (pixels, metres): the
                                      # homography; default the ideal pinhole over N
    lens_matrix = [fx, 0, cx, 0, fy, cy, 0, 0, 1]   # the lens (`seeingeye camera lens`): K,
    distortion = [k1, k2, p1, p2, k3] # and OpenCV's 4, 5, 8 or 12 coefficients; both or
                                      # neither; the points are then pixels as the lens shows them
    [[robot]]
    id = "obs1"
    role = "observer"                 # observer or actor
    start = [4, 3]
    port = "/dev/rfcomm0"             # a real e-puck; leave out to have the world simulate it
    [[fault]]
    at_step = 20
    kill = "obs1"

The launcher writes the checked config as JSON (`write_json`), and each process reads it back
with `read_json`, so nothing is parsed twice in two ways. Each key's meaning and default, once:
`base/launchkeys.py` (`seeingeye launch --keys`).
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from base import launchkeys
from base.camera import DISTORTION_COUNTS, HEIGHT, WIDTH, Camera, calibrated
from base.errors import InputError
from base.floor import CELL
from base.grid import FREE, Cell, cell_label, inside
from base.mapserver import load_map
from base.policy import LAUNCHED, POLICIES, Policy, load_algorithm
from base.scenario import Scenario
from base.world_kinds import WORLDS, WorldKind, world_kind

ROLES = ("observer", "actor")
RESERVED = ("world", "camera", "coordinator", "recorder", "launcher", "router", "bridge")
COORDINATIONS = ("coordinator", "auction")
CAMERAS = ("perfect", "rendered", "real")
#: the mission's own processes a [[fault]] may kill, besides the robots' agents
KILLABLE = ("coordinator", "recorder", "camera", "router", "world", "bridge")
_ID = re.compile(r"[A-Za-z][A-Za-z0-9_-]{0,31}")


@dataclass(frozen=True)
class Robot:
    id: str
    role: str
    start: Cell  # 0-based
    port: str = ""  # a real e-puck's serial port (/dev/rfcomm0); "": the world simulates it
    host: str = ""  # the [[host]] its agent runs on; "": the launcher's


@dataclass(frozen=True)
class Host:
    """A computer the mission's processes run on: where they listen, how they are started."""

    name: str
    address: str  # its processes listen here, and the others reach them here
    run: list[str] = field(default_factory=list)  # the launcher's prefix: ["ssh", "lab2"], …


@dataclass(frozen=True)
class Fault:
    """Halfway through step `at_step`, with the robots moving: SIGKILL the robot's process, or
    one of the mission's own (`kill`: the coordinator, recorder, camera, router or world); or
    from that step's command on, trap the robot in place (`trap`: the world stops moving it, an
    obstacle no sensor sees); or blind the camera for some steps (`blind`); or cut a robot's
    serial link for `seconds` (`cut`, physics)."""

    at_step: int
    kill: str = ""
    trap: str = ""
    blind: int = 0  # the camera delivers no frames for this many steps (camera = "rendered")
    cut: str = ""  # halfway through the step, the robot's serial link is out for `seconds`
    seconds: float = 0.0  # world seconds (physics: the robot drives on at its last speeds)


@dataclass(frozen=True)
class CameraSetup:
    """The ceiling camera: where its frames come from and how pixels map to the floor."""

    source: int | str = ""  # camera = "real": a VideoCapture index or a video file's path
    height: float = 2.5  # H, metres of the lens above the floor
    nadir: tuple[float, float] | None = None  # N, floor metres; None: the floor's centre
    points: list[tuple[float, float, float, float]] = field(default_factory=list)  # u, v, x, y
    lens_matrix: tuple[float, ...] | None = None  # K, row-major 3 × 3; None: no distortion
    distortion: tuple[float, ...] | None = None  # OpenCV's coefficients, with lens_matrix

    def camera(self, floor: tuple[float, float], size: tuple[int, int] | None = None) -> Camera:
        """The camera model: fitted to the marked points (pixels as the lens shows them,
        undistorted first when there is a lens), or the ideal pinhole."""
        if self.points:
            return calibrated(
                floor,
                self.points,
                height=self.height,
                nadir=self.nadir,
                size=size or (WIDTH, HEIGHT),
                lens_matrix=self.lens_matrix,
                distortion=self.distortion,
            )[0]
        camera = Camera(
            floor,
            self.height,
            nadir=self.nadir,
            lens_matrix=self.lens_matrix,
            distortion=self.distortion,
        )
        return camera if size is None else camera.sized(*size)


@dataclass(frozen=True)
class LaunchConfig:
    """A checked mission: the map, the team, the policy, the clock, the scripted faults."""

    name: str
    map: str
    robots: list[Robot]
    goal: Cell | None = None
    policy: Policy = field(default_factory=Policy)
    step_time: float = 6.0
    speed: float = 30.0
    max_steps: int = 1000
    report_timeout: float = 2.0
    control_period: float = 0.2  # Tc, world seconds: the camera's and the controller's period
    world: str = "physics"  # "physics": virtual e-pucks, wheels and DFL; "grid": cell hops
    camera: str = "perfect"  # "perfect": the world's poses; "rendered": camera_gps in the loop
    pose_noise: float = 0.0  # metres, ± on each axis of a camera pose (and ±noise/R on θ)
    slip: float = 0.0  # the share of every wheel step lost on the floor
    speed_noise: float = 0.0  # relative σ of each wheel's speed
    port: int = 0  # the world's loopback port; 0: a free one
    coordination: str = "coordinator"  # or "auction": no coordinator, the observers bid
    auction_faults: float = 0.0  # tests: each peer drops this share of the auction states it
    # receives, and receives as many again twice, the second copy late
    recorded: bool = False  # set by the launcher with --record: the mission waits for it
    restart_coordinator: bool = True  # [coordinator] restart: a dead one is started again
    restart_recorder: bool = True  # [recorder] restart: a dead one records a new file part
    restart_agents: bool = True  # [agent] restart: auction mode, a dead observer's comes back
    hosts: list[Host] = field(default_factory=list)
    placed: dict[str, str] = field(default_factory=dict)  # world, coordinator, recorder → host
    faults: list[Fault] = field(default_factory=list)
    camera_gps: CameraSetup = field(default_factory=CameraSetup)
    tls: bool = False  # [security] tls: Zenoh over TLS, mutual authentication, access rules
    certs: str = ""  # [security] certs: a folder made by `seeingeye certs`; "": made per run
    acl: bool = True  # [security] acl: the access rules (with TLS)
    router: str = ""  # [router]: "" peers meet at the world; "start": the launcher starts
    # `routers` of them; else the endpoints of routers already running, comma-separated
    routers: int = 1  # [router] count: how many the launcher starts (linked; clients know all)
    history: float = 15.0  # wall seconds of what it sent every publisher keeps (0: none)
    cell: float = 0.1  # metres of a map_server map (`map = "x.yaml"`) per cell of ours
    link: dict[str, float] = field(default_factory=dict)  # [link]: the virtual e-pucks'
    # serial links' faults (sim.radio.LinkFaults' fields); empty: a perfect wire
    ros2: str = ""  # [ros2] connect: rmw_zenoh's router, for the live bridge; "": no bridge
    ros2_domain: int = 0  # [ros2] domain: the ROS_DOMAIN_ID the bridge publishes in

    @property
    def router_endpoints(self) -> list[str]:
        """The endpoints of routers already running (none when the launcher starts them)."""
        return [] if self.router in ("", "start") else self.router.split(",")

    @property
    def kind(self) -> WorldKind:
        """The simulated world's kind (`base.world_kinds`)."""
        return world_kind(self.world)

    def ports(self, folder: Path) -> dict[str, str]:
        """Each robot's serial port: a real e-puck's, or for a simulated one of a world with
        wheels its pseudo-terminal in the run's folder (`<folder>/<id>.tty`); a robot
        without a link (on the grid) has none."""
        return {
            r.id: r.port or str(folder / f"{r.id}.tty")
            for r in self.robots
            if r.port or self.kind.wheels
        }

    @property
    def observers(self) -> list[Robot]:
        return [r for r in self.robots if r.role == "observer"]

    @property
    def actor_robot(self) -> Robot | None:
        return next((r for r in self.robots if r.role == "actor"), None)

    @property
    def wall_step(self) -> float:
        """Seconds of wall time per step."""
        return self.step_time / self.speed

    @property
    def wall_period(self) -> float:
        """Seconds of wall time per camera sample (Tc), at least 5 ms."""
        return max(self.control_period / self.speed, 0.005)

    def truth(self) -> np.ndarray:
        return load_map(self.map, self.cell)

    def write_json(self, path: Path) -> None:
        path.write_text(json.dumps(asdict(self), indent=1), encoding="utf-8")

    @staticmethod
    def read_json(path: str | Path) -> LaunchConfig:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        data["robots"] = [
            Robot(r["id"], r["role"], tuple(r["start"]), r["port"], r["host"])
            for r in data["robots"]
        ]
        data["hosts"] = [Host(**h) for h in data["hosts"]]
        data["faults"] = [Fault(**f) for f in data["faults"]]
        if data["goal"] is not None:
            data["goal"] = tuple(data["goal"])
        data["policy"] = Policy(**data["policy"])
        setup = data["camera_gps"]
        data["camera_gps"] = CameraSetup(
            setup["source"],
            setup["height"],
            None if setup["nadir"] is None else tuple(setup["nadir"]),
            [tuple(p) for p in setup["points"]],
            *(
                None if setup.get(key) is None else tuple(setup[key])
                for key in ("lens_matrix", "distortion")
            ),
        )
        return LaunchConfig(**data)

    def host_of(self, process: str) -> Host | None:
        """The host a process (a robot's id, "world", "coordinator", "recorder") runs on;
        None: the launcher's own, on loopback."""
        robot = next((r for r in self.robots if r.id == process), None)
        name = robot.host if robot is not None else self.placed.get(process, "")
        return next((h for h in self.hosts if h.name == name), None)

    @property
    def floor(self) -> tuple[float, float]:
        """The floor's size in metres along x (rows) and y (columns)."""
        rows, cols = self.truth().shape
        return rows * CELL, cols * CELL


_POLICY_KEYS = {f.name for f in fields(Policy)}
#: LaunchConfig's fields that the loader fills from tables, or the launcher sets: no keys
_FILLED = {
    "robots",
    "policy",
    "recorded",
    "restart_coordinator",
    "restart_recorder",
    "restart_agents",
    "hosts",
    "placed",
    "faults",
    "camera_gps",
    "tls",
    "certs",
    "acl",
    "router",
    "routers",
    "ros2",
    "ros2_domain",
    "link",
}
_TABLES = {
    "robot",
    "fault",
    "host",
    "camera_gps",
    "coordinator",
    "recorder",
    "agent",
    "security",
    "router",
    "ros2",
    "link",
}
_DEFAULTS = {f.name: f.default for f in fields(LaunchConfig)}
#: the plain values a launch file may set, each checked by `_typed`: LaunchConfig's own
#: fields and the policy's, so a field added to either is a key at once
_SETTINGS = ({f.name for f in fields(LaunchConfig)} - _FILLED - {"name", "map", "goal"}) | (
    _POLICY_KEYS
)
_TOP = _SETTINGS | {"name", "map", "goal"} | _TABLES
assert launchkeys.names() == _TOP, sorted(_TOP ^ launchkeys.names())  # one table of keys


def load(path: str | Path) -> LaunchConfig:
    """Read and check a launch file; every mistake is one InputError naming the file."""
    path = Path(path)
    where = str(path)
    data = _read(where, path)
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise InputError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(_TOP))})")
    if "map" not in data:
        raise InputError(f"{where}: no 'map'")
    map_path = (path.parent / str(data["map"])).resolve()
    robots = _robots(where, data)
    actors = [r for r in robots if r.role == "actor"]
    goal = _cell(where, "goal", data["goal"]) if "goal" in data else None
    if (goal is None) != (not actors):
        raise InputError(f"{where}: an actor needs a goal, and a goal needs an actor")
    faults = _faults(where, data, [r.id for r in robots])
    setup = camera_setup(where, path.parent, data.get("camera_gps", {}))
    hosts, placed = _hosts(where, data, robots)
    restart = _restarts(where, data)
    tls, certs, acl = _security(where, path.parent, data.get("security"))
    router, routers = _router(where, data.get("router"))
    ros2, domain = ros2_table(where, data.get("ros2"))
    link = link_table(where, data.get("link"))
    settings = _typed(where, {k: data[k] for k in _SETTINGS if k in data})
    try:  # the policy's own checks; its fields are the launch file's keys
        chosen = {k: settings.pop(k) for k in _POLICY_KEYS if k in settings}
        policy = replace(LAUNCHED, **chosen)
    except ValueError as err:
        raise InputError(f"{where}: {err}") from err
    config = LaunchConfig(
        name=str(data.get("name", path.stem)),
        map=str(map_path),
        robots=robots,
        goal=goal,
        policy=policy,
        faults=faults,
        camera_gps=setup,
        restart_coordinator=restart["coordinator"],
        restart_recorder=restart["recorder"],
        restart_agents=restart["agent"],
        hosts=hosts,
        placed=placed,
        tls=tls,
        certs=certs,
        acl=acl,
        router=router,
        routers=routers,
        ros2=ros2,
        ros2_domain=domain,
        link=link,
        **settings,
    )
    _check_floor(where, config)
    check_clock(config, where)
    _check_kills(where, config)
    return config


def _check_kills(where: str, config: LaunchConfig) -> None:
    """A kill of a process this mission does not run is refused."""
    runs = {
        "camera": config.camera != "perfect",
        "router": config.router == "start",
        "coordinator": config.coordination == "coordinator",
        "bridge": bool(config.ros2),
    }
    why = {
        "camera": 'camera = "perfect" runs no camera process',
        "router": "the launcher starts a router only for an empty [router] table",
        "coordinator": "auction mode runs no coordinator",
        "bridge": "only a [ros2] table runs the bridge",
    }
    for fault in config.faults:
        if not runs.get(fault.kill, True):
            raise InputError(f"{where}: [[fault]] kills the {fault.kill}, but {why[fault.kill]}")


def _read(where: str, path: Path) -> dict:
    """The file as TOML, or one line saying why it is not."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise InputError(f"{where}: cannot read: {err.strerror or err}") from err
    except UnicodeDecodeError as err:
        raise InputError(f"{where}: not UTF-8 text ({err.reason} at byte {err.start})") from err
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"{where}: not TOML: {err}") from err


def _robots(where: str, data: dict) -> list[Robot]:
    """The [[robot]] tables: distinct ids, one actor at most."""
    robots = [_robot(where, i, r) for i, r in enumerate(_tables(where, data, "robot"), 1)]
    ids = [r.id for r in robots]
    for rid in ids:
        if ids.count(rid) > 1:
            raise InputError(f"{where}: robot id {rid!r} is used twice")
    actors = [r for r in robots if r.role == "actor"]
    if len(actors) > 1:
        raise InputError(f"{where}: {len(actors)} actors; a mission has at most one")
    return robots


def _faults(where: str, data: dict, ids: list[str]) -> list[Fault]:
    """The [[fault]] tables: each kills or traps a robot (or kills one of the mission's own
    processes), or blinds the camera, at a step."""
    faults = []
    for f in _tables(where, data, "fault"):
        if set(f) not in (
            {"at_step", "kill"},
            {"at_step", "trap"},
            {"at_step", "blind"},
            {"at_step", "cut", "seconds"},
        ):
            raise InputError(
                f"{where}: a [[fault]] has at_step and kill, trap or blind, or cut and seconds, "
                f"got {sorted(f)}"
            )
        if "cut" in f:
            seconds = f["seconds"]
            if f["cut"] not in ids:
                raise InputError(f"{where}: [[fault]] cuts {f['cut']!r}, which is not a robot")
            if (
                isinstance(seconds, bool)
                or not isinstance(seconds, int | float)
                or not (0 < seconds <= 600)
            ):
                raise InputError(f"{where}: [[fault]] seconds must be in (0, 600], got {seconds!r}")
            faults.append(
                Fault(_int(where, "at_step", f["at_step"], 0), cut=f["cut"], seconds=float(seconds))
            )
            continue
        if "blind" in f:
            faults.append(
                Fault(
                    _int(where, "at_step", f["at_step"], 0),
                    blind=_int(where, "blind", f["blind"], 1),
                )
            )
            continue
        what = "kill" if "kill" in f else "trap"
        processes = KILLABLE if what == "kill" else ()
        if f[what] not in ids and f[what] not in processes:
            raise InputError(
                f"{where}: [[fault]] {what}s {f[what]!r}, which is not a robot"
                + (f" nor one of {', '.join(KILLABLE)}" if processes else "")
            )
        faults.append(Fault(_int(where, "at_step", f["at_step"], 0), **{what: str(f[what])}))
    return faults


def _hosts(where: str, data: dict, robots: list[Robot]) -> tuple[list[Host], dict[str, str]]:
    """The [[host]] tables, and which host runs the world, the coordinator and the recorder:
    with hosts, every process is on one of them."""
    hosts, placed = [], {}
    for i, table in enumerate(_tables(where, data, "host"), 1):
        host, runs = _host(where, i, table)
        hosts.append(host)
        for process in runs:
            if process in placed:
                raise InputError(f"{where}: two [[host]]s run the {process}")
            placed[process] = host.name
    if len({h.name for h in hosts}) < len(hosts):
        raise InputError(f"{where}: two [[host]]s have one name")
    for robot in robots:
        if robot.host and robot.host not in {h.name for h in hosts}:
            raise InputError(f"{where}: robot {robot.id}'s host {robot.host!r} is no [[host]]")
    if hosts:  # every process on some host: one left on loopback could be reached by none
        if "world" not in placed:
            raise InputError(f'{where}: with [[host]]s, one of them must have runs = ["world"]')
        for process in ("coordinator", "recorder"):
            placed.setdefault(process, placed["world"])
        for robot in robots:
            if not robot.host:
                raise InputError(f"{where}: robot {robot.id} has no host (there are [[host]]s)")
    return hosts, placed


def _restarts(where: str, data: dict) -> dict[str, bool]:
    """[coordinator], [recorder] and [agent] restart: whether a dead one is started again."""
    restart = {}
    for name in ("coordinator", "recorder", "agent"):
        entry = data.get(name, {})
        if not isinstance(entry, dict) or not set(entry) <= {"restart"}:
            raise InputError(f"{where}: [{name}] may hold restart = true or false")
        restart[name] = entry.get("restart", True)
        if not isinstance(restart[name], bool):
            raise InputError(f"{where}: [{name}] restart must be true or false")
    return restart


def _check_floor(where: str, config: LaunchConfig) -> None:
    """The map, its calibration and the robots' starts, checked against each other."""
    truth = load_map(config.map, config.cell)  # a MapError names the map file
    setup, robots = config.camera_gps, config.robots
    if setup.points:  # a bad calibration is refused now, not when the camera starts
        try:
            setup.camera((truth.shape[0] * CELL, truth.shape[1] * CELL))
        except InputError as err:
            raise InputError(f"{where}: [camera_gps] {err}") from err
    for robot in robots:  # named by id; Scenario.check below covers the rest
        if not inside(truth.shape, robot.start):
            raise InputError(
                f"{where}: robot {robot.id}'s start {cell_label(robot.start)} is "
                f"outside the {truth.shape[0]} × {truth.shape[1]} map"
            )
        if truth[robot.start] != FREE:
            raise InputError(
                f"{where}: robot {robot.id}'s start {cell_label(robot.start)} is an obstacle"
            )
    observers = tuple(r.start for r in robots if r.role == "observer")
    actor = config.actor_robot.start if config.actor_robot is not None else None
    Scenario(truth, observers, actor, config.goal, name=where).check()


#: The shortest wall-clock Tc the DFL loop is run at: below it, a pose's ~1–2 ms trip over
#: the bus is a large share of a sample, and the loop falls behind its reference.
MIN_WALL_TC = 0.004
#: The longest Tc the DFL loop is stable at with its gains: ξ's Euler update diverges past
#: 2 / Kd = 0.71 s, and pose lag lowers that; half a second keeps a margin.
MAX_TC = 0.5


def check_clock(config: LaunchConfig, where: str) -> None:
    """Refuse a physics clock the control loop cannot keep."""
    wall = config.control_period / config.speed
    if any(f.blind for f in config.faults) and config.camera != "rendered":
        raise InputError(f'{where}: a blind [[fault]] needs camera = "rendered"')
    if config.camera == "rendered" and not config.kind.wheels:
        wheeled = " or ".join(f'"{k.name}"' for k in WORLDS.values() if k.wheels)
        raise InputError(
            f'{where}: camera = "rendered" draws e-pucks, which world = "{config.world}" has '
            f"not: use world = {wheeled}"
        )
    if config.auction_faults and config.coordination != "auction":
        raise InputError(f'{where}: auction_faults are faults of coordination = "auction"')
    if config.camera == "real":
        simulated = [r.id for r in config.robots if not r.port]
        if simulated:
            raise InputError(
                f'{where}: camera = "real" sees only real e-pucks; robot {simulated[0]} has '
                f"no port (give every robot one, or use the rendered camera)"
            )
        if config.camera_gps.source == "":
            raise InputError(f'{where}: camera = "real" needs [camera_gps] source')
    if config.kind.wheels and config.control_period > MAX_TC:
        raise InputError(
            f"{where}: with physics, control_period (Tc) must be at most {MAX_TC:g} s: the "
            f"DFL loop's gains are stable only below that (the lab ran 0.2 s)"
        )
    if config.kind.wheels and wall < MIN_WALL_TC:
        raise InputError(
            f"{where}: with physics, Tc / speed = {1e3 * wall:.2f} ms of wall time per control "
            f"sample, under the {1e3 * MIN_WALL_TC:g} ms the loop can keep; lower the speed "
            f'(at most {config.control_period / MIN_WALL_TC:g}) or use world = "grid"'
        )


def _security(where: str, folder: Path, table: object) -> tuple[bool, str, bool]:
    """[security]: (tls, certs folder, acl)."""
    if table is None:
        return False, "", True
    if not isinstance(table, dict) or not set(table) <= {"tls", "certs", "acl"}:
        raise InputError(f"{where}: [security] may hold tls, certs and acl")
    tls, acl = table.get("tls", True), table.get("acl", True)
    if not isinstance(tls, bool) or not isinstance(acl, bool):
        raise InputError(f"{where}: [security] tls and acl must be true or false")
    certs = table.get("certs", "")
    if not isinstance(certs, str):
        raise InputError(f"{where}: [security] certs must be a folder's path")
    if certs:
        certs = str((folder / certs).resolve())
        if not Path(certs).is_dir():
            raise InputError(f"{where}: [security] certs {certs} is no folder")
    return tls, certs, acl


def _router(where: str, table: object) -> tuple[str, int]:
    """[router]: "start" and how many (`count`: the launcher starts them), or the endpoints of
    routers already running (`endpoint`: one, or a list)."""
    if table is None:
        return "", 1
    if not isinstance(table, dict) or not set(table) <= {"endpoint", "count"} or len(table) > 1:
        raise InputError(
            f"{where}: [router] may hold endpoint (routers already running) or count "
            "(how many the launcher starts)"
        )
    count = table.get("count", 1)
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 4:
        raise InputError(f"{where}: [router] count must be 1 to 4, got {count!r}")
    endpoints = table.get("endpoint", "start")
    if endpoints == "start":
        return "start", count
    endpoints = [endpoints] if isinstance(endpoints, str) else endpoints
    if (
        not isinstance(endpoints, list)
        or not endpoints
        or not all(
            isinstance(e, str) and re.fullmatch(r"(tcp|tls)/[^/:,]+:\d{1,5}", e) for e in endpoints
        )
    ):
        raise InputError(
            f"{where}: [router] endpoint must be like tcp/10.0.0.1:7447, or a list of such"
        )
    return ",".join(endpoints), 1


#: where rmw_zenoh's router listens by default (`ros2 run rmw_zenoh_cpp rmw_zenohd`)
ROS2_ROUTER = "tcp/127.0.0.1:7447"


def ros2_endpoint(where: str, endpoint: object) -> str:
    """An endpoint of rmw_zenoh's router, checked (plain TCP, as rmw_zenoh's default is)."""
    if not isinstance(endpoint, str) or not re.fullmatch(r"tcp/[^/:,]+:\d{1,5}", endpoint):
        raise InputError(
            f"{where}: the ROS 2 endpoint must be like {ROS2_ROUTER}, got {endpoint!r}"
        )
    return endpoint


#: a [link] table's keys, their defaults (a loaded piconet: sim.radio) and highest values
LINK = {
    "latency": (0.020, 5.0),
    "jitter": (0.015, 5.0),
    "loss": (1e-4, 0.5),
    "corruption": (1e-4, 0.5),
    "outage": (1.5, 600.0),
    "outage_every": (120.0, 1e6),
}


def link_table(where: str, table: object) -> dict[str, float]:
    """[link]: the virtual e-pucks' link faults, each key defaulted (sim.radio); none: a
    perfect wire."""
    if table is None:
        return {}
    if not isinstance(table, dict) or not set(table) <= set(LINK):
        raise InputError(f"{where}: [link] may hold {', '.join(LINK)}")
    out = {}
    for key, (default, top) in LINK.items():
        value = table.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= top:
            raise InputError(
                f"{where}: [link] {key} must be a number in [0, {top:g}], got {value!r}"
            )
        out[key] = float(value)
    if out["jitter"] > out["latency"]:
        raise InputError(f"{where}: [link] jitter must not exceed latency")
    return out


def ros2_table(where: str, table: object) -> tuple[str, int]:
    """[ros2]: the live bridge, on: rmw_zenoh's router (`connect`, default ROS2_ROUTER) and
    the ROS domain (`domain`, default 0)."""
    if table is None:
        return "", 0
    if not isinstance(table, dict) or not set(table) <= {"connect", "domain"}:
        raise InputError(f"{where}: [ros2] may hold connect (rmw_zenoh's router) and domain")
    domain = table.get("domain", 0)
    if isinstance(domain, bool) or not isinstance(domain, int) or not 0 <= domain <= 232:
        raise InputError(
            f"{where}: [ros2] domain must be a ROS_DOMAIN_ID, 0 to 232, got {domain!r}"
        )
    return ros2_endpoint(where, table.get("connect", ROS2_ROUTER)), domain


def camera_setup(where: str, folder: Path, table: object) -> CameraSetup:
    """The [camera_gps] table, checked; a video file's path is taken from the launch file's
    folder."""
    known = {"source", "height", "nadir", "points", "lens_matrix", "distortion"}
    if not isinstance(table, dict) or not set(table) <= known:
        extra = sorted(set(table) - known) if isinstance(table, dict) else []
        raise InputError(
            f"{where}: [camera_gps] may hold {', '.join(sorted(known))}"
            + (f"; {extra[0]!r} is not one of them" if extra else "")
        )
    source = table.get("source", "")
    wrong = isinstance(source, bool) or not isinstance(source, int | str) or source == ""
    if wrong and "source" in table:
        raise InputError(
            f"{where}: [camera_gps] source must be a camera index (0, 1, …) or a video file"
        )
    if isinstance(source, int) and source < 0:
        raise InputError(f"{where}: [camera_gps] source must be a camera index ≥ 0, got {source}")
    if isinstance(source, str) and source and "://" not in source:  # a stream's URL stays
        source = str((folder / source).resolve())
    height = table.get("height", 2.5)
    if isinstance(height, bool) or not isinstance(height, int | float) or not 0.3 <= height <= 20:
        raise InputError(
            f"{where}: [camera_gps] height must be metres in [0.3, 20], got {height!r}"
        )
    nadir = table.get("nadir")
    if nadir is not None and not _numbers(nadir, 2):
        raise InputError(f"{where}: [camera_gps] nadir must be [x, y], floor metres")
    points = table.get("points", [])
    if not isinstance(points, list) or not all(_numbers(p, 4) for p in points):
        raise InputError(
            f"{where}: [camera_gps] points must be a list of [u, v, x, y]: a marked floor "
            f"point's pixel and its place on the floor in metres"
        )
    lens_matrix, distortion = lens_keys(f"{where}: [camera_gps]", table)
    return CameraSetup(
        source,
        float(height),
        None if nadir is None else (float(nadir[0]), float(nadir[1])),
        [tuple(float(n) for n in p) for p in points],
        lens_matrix,
        distortion,
    )


def lens_keys(where: str, table: dict) -> tuple[tuple[float, ...] | None, tuple[float, ...] | None]:
    """A table's `lens_matrix` (K, 9 numbers: fx 0 cx / 0 fy cy / 0 0 1) and `distortion`
    (OpenCV's 4, 5, 8 or 12 coefficients), checked, one line a mistake: both or neither."""
    matrix, coefficients = table.get("lens_matrix"), table.get("distortion")
    if (matrix is None) != (coefficients is None):
        given, missing = "lens_matrix", "distortion"
        if matrix is None:
            given, missing = missing, given
        raise InputError(
            f"{where} {given} needs {missing} too: a lens is both (`seeingeye camera lens` "
            "prints them)"
        )
    if matrix is None or coefficients is None:
        return None, None
    k = _finite(where, "lens_matrix", matrix, "K row by row, [fx, 0, cx, 0, fy, cy, 0, 0, 1]")
    if len(k) != 9:
        raise InputError(
            f"{where} lens_matrix must be 9 numbers, K row by row [fx, 0, cx, 0, fy, cy, 0, 0, "
            f"1], got {len(k)}"
        )
    if any(k[i] != 0 for i in (1, 3, 6, 7)) or k[8] != 1:
        raise InputError(
            f"{where} lens_matrix must be [fx, 0, cx, 0, fy, cy, 0, 0, 1] (OpenCV's camera "
            "matrix: no skew)"
        )
    if k[0] <= 0 or k[4] <= 0:
        raise InputError(
            f"{where} lens_matrix's focal lengths fx, fy must be > 0 pixels, got {k[0]:g}, {k[4]:g}"
        )
    counts = ", ".join(map(str, DISTORTION_COUNTS[:-1])) + f" or {DISTORTION_COUNTS[-1]}"
    named = "k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4]]]"
    d = _finite(where, "distortion", coefficients, f"OpenCV's {counts} coefficients, {named}")
    if len(d) not in DISTORTION_COUNTS:
        raise InputError(
            f"{where} distortion must be OpenCV's {counts} coefficients, {named}, got {len(d)}"
        )
    return k, d


def _finite(where: str, key: str, value: object, what: str) -> tuple[float, ...]:
    """A list of finite numbers, or one line saying what it must be."""
    if not isinstance(value, list) or not _numbers(value, len(value)):
        raise InputError(f"{where} {key} must be a list of numbers: {what}")
    if not all(math.isfinite(n) for n in value):
        raise InputError(f"{where} {key} holds a number that is not finite: {what}")
    return tuple(float(n) for n in value)


def _numbers(value: object, count: int) -> bool:
    return (
        isinstance(value, list)
        and len(value) == count
        and all(isinstance(n, int | float) and not isinstance(n, bool) for n in value)
    )


def _tables(where: str, data: dict, key: str) -> list[dict]:
    tables = data.get(key, [])
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise InputError(f"{where}: '{key}' must be a list of [[{key}]] tables")
    return tables


PLACED = ("world", "coordinator", "recorder")  # what a [[host]] may `runs` besides agents


def _host(where: str, index: int, table: dict) -> tuple[Host, list[str]]:
    if not {"name", "address"} <= set(table) <= {"name", "address", "run", "runs"}:
        raise InputError(
            f"{where}: [[host]] {index} needs name and address (and may have run and runs), "
            f"got {sorted(table)}"
        )
    name, address, run = table["name"], table["address"], table.get("run", [])
    runs = table.get("runs", [])
    if not isinstance(runs, list) or not all(p in PLACED for p in runs):
        raise InputError(f"{where}: [[host]] {index}: runs may list {', '.join(PLACED)}")
    if not isinstance(name, str) or not _ID.fullmatch(name):
        raise InputError(f"{where}: [[host]] {index}: name {name!r} must be a plain word")
    if not isinstance(address, str) or not re.fullmatch(r"[A-Za-z0-9.:-]+", address):
        raise InputError(f"{where}: host {name}: address must be an IP address or a host name")
    if not isinstance(run, list) or not all(isinstance(a, str) and a for a in run):
        raise InputError(
            f'{where}: host {name}: run must be a command prefix such as ["ssh", "{name}"]'
        )
    return Host(name, address, list(run)), list(runs)


def _robot(where: str, index: int, table: dict) -> Robot:
    if not {"id", "role", "start"} <= set(table) <= {"id", "role", "start", "port", "host"}:
        raise InputError(
            f"{where}: robot {index} needs id, role and start (and may have port and host), "
            f"got {sorted(table)}"
        )
    rid, role = table["id"], table["role"]
    if not isinstance(rid, str) or not _ID.fullmatch(rid):
        raise InputError(
            f"{where}: robot {index}: id {rid!r} must be a letter then letters, digits, _ or -"
        )
    if rid in RESERVED or re.fullmatch(r"router\d+", rid):
        raise InputError(f"{where}: robot id {rid!r} is the name of a process; choose another")
    if role not in ROLES:
        raise InputError(f"{where}: robot {rid}: role {role!r} is not one of {ROLES}")
    port = table.get("port", "")
    if "port" in table and (not isinstance(port, str) or not port.strip()):
        raise InputError(f"{where}: robot {rid}: port must be a device path like /dev/rfcomm0")
    host = table.get("host", "")
    if not isinstance(host, str):
        raise InputError(f"{where}: robot {rid}: host must be the name of a [[host]]")
    return Robot(rid, role, _cell(where, f"robot {rid}'s start", table["start"]), port, host)


def _cell(where: str, what: str, value: object) -> Cell:
    if not (
        isinstance(value, list)
        and len(value) == 2
        and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        raise InputError(f"{where}: {what} must be [k, j], two integers, 1-based")
    return value[0] - 1, value[1] - 1


def _int(where: str, key: str, value: object, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise InputError(f"{where}: {key} must be an integer ≥ {low}, got {value!r}")
    return value


def _typed(where: str, settings: dict) -> dict:
    out: dict[str, object] = {}
    for key, value in settings.items():
        if key == "algorithm":
            try:  # a name of the table, or a plug-in that imports
                load_algorithm(value if isinstance(value, str) else repr(value))
            except ValueError as err:
                raise InputError(f"{where}: {err}") from None
            out[key] = value
        elif key in ("actor", "method"):
            choices = {"actor": POLICIES}.get(key)
            if not isinstance(value, str) or (choices and value not in choices):
                raise InputError(f"{where}: {key} must be one of {choices}, got {value!r}")
            out[key] = value
        elif key in ("give_way", "escape"):
            if not isinstance(value, bool):
                raise InputError(f"{where}: {key} must be true or false")
            out[key] = value
        elif key == "max_steps":
            out[key] = _int(where, key, value, 1)
        elif key == "port":
            port = _int(where, key, value, 0)
            if port > 65535:
                raise InputError(f"{where}: port must be 0–65535, got {port}")
            out[key] = port
        elif key == "world":
            try:  # a kind of the table, or a plug-in's that imports
                world_kind(value if isinstance(value, str) else repr(value))
            except ValueError as err:
                raise InputError(f"{where}: {err}") from None
            out[key] = value
        elif key == "coordination":
            if value not in COORDINATIONS:
                raise InputError(
                    f"{where}: coordination must be one of {COORDINATIONS}, got {value!r}"
                )
            out[key] = value
        elif key == "camera":
            if value not in CAMERAS:
                raise InputError(f"{where}: camera must be one of {CAMERAS}, got {value!r}")
            out[key] = value
        elif key in ("pose_noise", "slip", "speed_noise", "auction_faults"):
            top = {"pose_noise": 0.02, "slip": 1.0, "speed_noise": 0.5, "auction_faults": 0.9}[key]
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not (0 <= value <= top)
            ):
                raise InputError(f"{where}: {key} must be a number in [0, {top:g}], got {value!r}")
            out[key] = float(value)
        else:
            number = not isinstance(value, bool) and isinstance(value, int | float)
            zero_ok = key in ("alpha", "penalty", "history")
            high = _HIGHEST.get(key, 1e6)
            if not number or not (0 < value <= high or (zero_ok and value == 0)):
                raise InputError(f"{where}: {key} must be a number in (0, {high:g}], got {value!r}")
            out[key] = float(value)
    tc, t = (out.get(k, _DEFAULTS[k]) for k in ("control_period", "step_time"))
    if tc > t:  # type: ignore[operator]
        raise InputError(f"{where}: control_period (Tc) must not exceed step_time (T)")
    return out


#: Upper bounds that keep every clock and timeout a real number of seconds.
_HIGHEST = {
    "step_time": 3600.0,
    "control_period": 60.0,
    "speed": 10_000.0,
    "report_timeout": 600.0,
    "cell": 10.0,
    "history": 600.0,
}


def relocated(path: str | Path) -> str:
    """A launch file's text with its map's path made absolute: the text can then be changed
    and written anywhere (the soak's, the benchmarks' and the tests' variants of shipped
    files)."""
    path = Path(path)
    return path.read_text(encoding="utf-8").replace('"../maps/', f'"{path.parent.parent}/maps/')


def with_settings(path: str | Path, **settings: object) -> str:
    """A launch file's text (`relocated`) with top-level settings set: each key's line before
    the first table goes, and the new values come first (numbers, strings, booleans)."""
    lines = relocated(path).splitlines()
    first = next((i for i, line in enumerate(lines) if line.lstrip().startswith("[")), len(lines))
    kept = [
        line
        for i, line in enumerate(lines)
        if i >= first or line.split("=")[0].strip() not in settings
    ]
    head = [f"{key} = {json.dumps(value)}" for key, value in settings.items()]
    return "\n".join(head + kept) + "\n"


def describe(config: LaunchConfig) -> str:
    team = ", ".join(f"{r.id} ({r.role}) at {cell_label(r.start)}" for r in config.robots)
    return f"{config.name}: {Path(config.map).name}, {config.policy.algorithm}, {team}"
