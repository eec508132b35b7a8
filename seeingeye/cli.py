"""The `seeingeye` command line: parse, run one command, turn user mistakes into one line."""

from __future__ import annotations

import argparse
import importlib
import math
import sys
from collections.abc import Callable, Sequence

from base.errors import InputError
from seeingeye.paths import MAPS, launch_file, map_file

DEFAULT_MAP = MAPS / "navlab.txt"
_NO_GIVE_WAY = "the paper's rules only: the actor never steps aside, nor observers for it"


def _number(kind: type, low: float, high: float = math.inf) -> Callable[[str], float]:
    """An argparse type: a finite `kind` in [low, high]."""

    def parse(text: str) -> float:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (low <= value <= high and math.isfinite(value)):
            bounds = f"from {low:g}" if high == math.inf else f"from {low:g} to {high:g}"
            raise argparse.ArgumentTypeError(f"{text!r}: expected {bounds}")
        return value

    return parse


_COUNT = _number(int, 1)
_NON_NEGATIVE = _number(float, 0)
_CELL = _number(float, 0.01, 10)


def _algorithm(name: str) -> str:
    """An exploration algorithm's name: the table's, or a plug-in's that imports."""
    from base.policy import load_algorithm

    try:
        load_algorithm(name)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return name


def _world(name: str) -> str:
    """A world kind's name: the table's, or a plug-in's that imports."""
    from base.world_kinds import world_kind

    try:
        world_kind(name)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return name


class _Version(argparse.Action):
    """--version, asking git for the commit only when it is given."""

    def __init__(self, option_strings: list[str], dest: str, **kwargs: object) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, *_: object) -> None:
        from seeingeye.provenance import git_commit, version

        commit = git_commit()
        print(f"seeingeye {version()}" + (f" (git {commit[:12]})" if commit else ""))
        parser.exit()


_CELL_HELP = "metres of a map_server .yaml map per cell of ours (0.1)"


def _explore_parser(sub: argparse._SubParsersAction) -> None:
    from base.policy import ALGORITHMS, METHODS, POLICIES

    ex = sub.add_parser("explore", help="one run of the step simulator")
    ex.add_argument("--map", required=True, type=map_file, help="map file (# obstacle, . free)")
    ex.add_argument("--cell", type=_CELL, default=0.1, help=_CELL_HELP)
    ex.add_argument("--observers", type=_COUNT, help="number of observers (3, or --starts')")
    ex.add_argument(
        "--algorithm",
        type=_algorithm,
        default="C",
        metavar="NAME",
        help=f"{', '.join(ALGORITHMS)} or a plug-in, module:attribute (C)",
    )
    ex.add_argument("--alpha", type=_NON_NEGATIVE, default=30.0, help="C's distance weight (30)")
    ex.add_argument("--penalty", type=_NON_NEGATIVE, default=1.0, help="EB's visit penalty (1)")
    ex.add_argument("--actor", choices=POLICIES, help="add the blind actor with this policy")
    ex.add_argument("--goal", help="the actor's goal K,J (1-based)")
    ex.add_argument("--actor-start", help="the actor's start K,J")
    ex.add_argument(
        "--starts",
        help='observers\' starts "K,J;K,J;..." (default: ⟨2+2i, 2⟩, i = 1..N), or "team": '
        "the team (and with --actor, the actor and its goal) deployed together from --seed",
    )
    ex.add_argument("--seed", type=_number(int, 0), default=0, help="--starts team: the draw (0)")
    ex.add_argument("--method", choices=METHODS, default="auto", help="path planner (auto)")
    ex.add_argument("--no-give-way", action="store_true", help=_NO_GIVE_WAY)
    ex.add_argument(
        "--escape",
        action="store_true",
        help="on a cycle of C / NC's plan, move by EB until a new cell is seen (as missions do)",
    )
    ex.add_argument("--max-steps", type=_COUNT, default=5000, help="stop after this many steps")
    ex.add_argument("--json", metavar="OUT", help="write the run as JSON")


def _plan_parser(sub: argparse._SubParsersAction) -> None:
    from base.policy import METHODS

    pl = sub.add_parser("plan", help="one shortest path, drawn on the map")
    pl.add_argument("--map", required=True, type=map_file, help="map file (# . and ? for unknown)")
    pl.add_argument("--cell", type=_CELL, default=0.1, help=_CELL_HELP)
    pl.add_argument("--from", dest="start", required=True, help="start K,J")
    pl.add_argument("--to", dest="goal", required=True, help="goal K,J")
    pl.add_argument("--role", choices=("observer", "actor"), default="observer")
    pl.add_argument("--method", choices=METHODS, default="auto")
    pl.add_argument("--json", action="store_true", help="print the result as JSON")


def _experiment_parser(sub: argparse._SubParsersAction) -> None:
    xp = sub.add_parser("experiment", help="the paper's experiments, beside its tables")
    xp.add_argument("which", choices=("exploration", "actor"))
    xp.add_argument(
        "--map", default=str(DEFAULT_MAP), type=map_file, help="map file (maps/navlab.txt)"
    )
    xp.add_argument("--cell", type=_CELL, default=0.1, help=_CELL_HELP)
    xp.add_argument(
        "--starts",
        choices=("paper", "team"),
        help="the paper's fixed starts (navlab's floor: the default there), or each trial's "
        "team deployed together on a seeded free cell (the default on any other floor)",
    )
    xp.add_argument("--seed", type=_number(int, 0), default=0, help="--starts team: the draws (0)")
    xp.add_argument(
        "--add",
        type=_algorithm,
        action="append",
        default=[],
        metavar="ALGORITHM",
        help="rows of this algorithm too (a plug-in, module:attribute); with 'actor', with OA",
    )
    xp.add_argument("--trials", type=_number(int, 1, 20), default=20, help="per row, 1–20 (20)")
    xp.add_argument(
        "--max-observers", type=_number(int, 1, 7), default=4, help="rows for 1..N observers (4)"
    )
    xp.add_argument("--max-steps", type=_COUNT, default=3000, help="per-run step guard (3000)")
    xp.add_argument("--no-give-way", action="store_true", help=_NO_GIVE_WAY)
    xp.add_argument(
        "--jobs", type=_number(int, 0), default=0, help="worker processes (0: one per core)"
    )
    xp.add_argument("--json", metavar="OUT", help="write the rows as JSON")
    xp.add_argument("--plot", metavar="DIR", help="write η(n) and γ(n) PNGs (exploration)")


def _launch_parser(sub: argparse._SubParsersAction) -> None:
    from base import logs

    la = sub.add_parser("launch", help="run a mission as processes over Zenoh")
    la.add_argument(
        "file", type=launch_file, nargs="?", help="launch file (TOML), e.g. launch/navlab.toml"
    )
    la.add_argument("--keys", action="store_true", help="print the launch file's keys, and exit")
    la.add_argument("--speed", type=_number(float, 0.01), help="world time per wall time")
    la.add_argument("--world", type=_world, help="override the launch file's world")
    la.add_argument(
        "--coordination",
        choices=("coordinator", "auction"),
        help="override the launch file's coordination",
    )
    la.add_argument("--namespace", help="the run's key prefix (default: a fresh one)")
    la.add_argument("--json", metavar="OUT", help="write the run as `explore --json` does")
    logs.add_argument(la)  # every process it starts logs at this level
    la.add_argument("--record", metavar="FILE", help="record all traffic to MCAP (Foxglove)")
    la.add_argument(
        "--live",
        action="store_true",
        help="serve the mission live to the Foxglove app (WebSocket, ws://127.0.0.1:8765)",
    )
    la.add_argument(
        "--live-port", type=_number(int, 1, 65535), default=8765, help="--live's port (8765)"
    )
    la.add_argument(
        "--tls",
        action="store_true",
        help="Zenoh over TLS, with access rules (certs: [security] certs, or fresh ones)",
    )
    la.add_argument(
        "--ros2",
        nargs="?",
        const="launch-file",
        metavar="ENDPOINT",
        help="a live bridge to ROS 2 over rmw_zenoh at ENDPOINT ([ros2] connect, or "
        "tcp/127.0.0.1:7447)",
    )


def _certs_parser(sub: argparse._SubParsersAction) -> None:
    ce = sub.add_parser("certs", help="a team's CA and certificates, for TLS on the bus")
    ce.add_argument("out", help="the folder to write (a CA already there is kept)")
    who = ce.add_mutually_exclusive_group(required=True)
    who.add_argument("--launch", metavar="FILE", help="one certificate per process of FILE")
    who.add_argument("--names", help="comma-separated names (robot ids, coordinator, …)")
    ce.add_argument("--days", type=_number(int, 1, 36500), default=365, help="validity (365)")
    ce.add_argument("--address", action="append", default=[], help="a host the certificates name")


def _router_parser(sub: argparse._SubParsersAction) -> None:
    from base import logs
    from seeingeye.router import add_arguments

    ro = sub.add_parser("router", help="a Zenoh router for the processes to meet at")
    add_arguments(ro)
    logs.add_argument(ro)


def _record_parser(sub: argparse._SubParsersAction) -> None:
    rec = sub.add_parser(
        "record",
        help="recordings: info, recover a cut file, Foxglove layout, a camera frame, replay, "
        "the mission drawn (plot a step, video of all)",
    )
    rec.add_argument(
        "which",
        choices=("info", "recover", "layout", "frame", "play", "plot", "video", "export"),
    )
    rec.add_argument("file", help="an MCAP file written by --record (layout: where to write)")
    rec.add_argument(
        "--out",
        help="recover: the rebuilt file (FILE.recovered.mcap); frame, plot: the PNG (FILE.png); "
        "video: the MP4 (FILE.mp4)",
    )
    rec.add_argument(
        "--at",
        type=_number(float, 0, 1e6),
        help="frame: seconds into the recording (half-way); plot: the step (the last)",
    )
    rec.add_argument(
        "--fps", type=_number(float, 0.5, 60), default=5.0, help="video: steps a second (5)"
    )
    rec.add_argument(
        "--speed", type=_number(float, 0.01, 1000), help="play: times the recorded pace (1)"
    )
    rec.add_argument("--namespace", help="play: publish under this namespace (the recorded one)")
    rec.add_argument("--listen", help="play: the endpoint to listen on (tcp/127.0.0.1:0)")
    rec.add_argument("--connect", action="append", help="play: an endpoint to connect to")
    rec.add_argument(
        "--delay", type=_number(float, 0, 60), default=1.0, help="play: seconds before (1)"
    )
    rec.add_argument("--live", action="store_true", help="play: also serve Foxglove live")
    rec.add_argument(
        "--launch", metavar="FILE", help="play: join this launch file's team ([security])"
    )
    rec.add_argument("--tls", action="store_true", help="play: TLS even if FILE says not")
    rec.add_argument(
        "--live-port", type=_number(int, 0, 65535), default=8765, help="play: --live's port"
    )
    rec.add_argument(
        "--ros2", metavar="DIR", help="export: a rosbag2 bag (a new folder) for ros2 bag play"
    )


def _epuck_parser(sub: argparse._SubParsersAction) -> None:
    ep = sub.add_parser("epuck", help="talk to one e-puck over its serial port (a diagnostic)")
    ep.add_argument("--port", required=True, help="/dev/rfcomm0, or a virtual one's device")
    ep.add_argument("--timeout", type=_number(float, 0.01, 60), default=0.5, help="seconds (0.5)")
    ep_sub = ep.add_subparsers(dest="action", required=True, metavar="ACTION")
    ep_sub.add_parser("ping", help="version, round trip, step counters")
    ep_sub.add_parser("stop", help="wheels to zero")
    dr = ep_sub.add_parser("drive", help="drive, then stop")
    dr.add_argument("--left", type=_number(int, -1000, 1000), required=True, help="steps/s")
    dr.add_argument("--right", type=_number(int, -1000, 1000), required=True, help="steps/s")
    dr.add_argument("--seconds", type=_number(float, 0, 60), default=1.0)
    le = ep_sub.add_parser("leds", help="ring, body and front LEDs")
    for name in ("ring", "body", "front"):
        le.add_argument(f"--{name}", choices=("on", "off", "toggle"))


def _lab_parser(sub: argparse._SubParsersAction) -> None:
    lb = sub.add_parser("lab", help="a real lab: check it before a run")
    lb.add_argument(
        "which", choices=("check",), help="check: FILE's robots, camera and floor, a preflight"
    )
    lb.add_argument("file", type=launch_file, help="the lab's launch file (TOML)")


def _camera_parser(sub: argparse._SubParsersAction) -> None:
    ca = sub.add_parser(
        "camera", help="the ceiling camera: its lens from checkerboard shots, its floor points"
    )
    ca.add_argument(
        "which",
        choices=("calibrate", "lens"),
        help="calibrate: the [camera_gps] table (floor points) from a frame of the empty floor; "
        "lens: its lens_matrix and distortion from checkerboard shots",
    )
    ca.add_argument(
        "--source",
        help="calibrate: the frame: device:N, video:PATH, image:PATH (or a .png, .jpg, .npy "
        "path), MODULE:FACTORY (default: --launch's [camera_gps] source)",
    )
    floor = ca.add_mutually_exclusive_group()
    floor.add_argument("--map", type=map_file, help="calibrate: the floor's map file")
    floor.add_argument(
        "--launch", type=launch_file, help="calibrate: a launch file (its map and camera)"
    )
    ca.add_argument(
        "--height", type=_number(float, 0.3, 20), help="the lens above the floor, m (2.5)"
    )
    ca.add_argument("--nadir", metavar="X,Y", help="the floor point under the lens, m (centre)")
    ca.add_argument(
        "--out",
        metavar="PREFIX",
        help="calibrate: PREFIX.toml, PREFIX-check.png (calibration); lens: this TOML file",
    )
    ca.add_argument(
        "--lens",
        metavar="FILE.toml",
        help="calibrate: the lens's lens_matrix and distortion (what camera lens --out writes; "
        "default: --launch's [camera_gps] own): the frame undistorted before the proposal",
    )
    ca.add_argument("--clicks", metavar="FILE", help="calibrate: points marked by hand")
    ca.add_argument("--grid", metavar="OUT.png", help="calibrate: the frame with a pixel grid")
    ca.add_argument(
        "--write", action="store_true", help="calibrate: put the table into --launch's file"
    )
    shots = ca.add_mutually_exclusive_group()
    shots.add_argument(
        "--images", nargs="+", metavar="GLOB", help="lens: the checkerboard shots' files"
    )
    shots.add_argument("--video", metavar="PATH", help="lens: a video of the checkerboard")
    ca.add_argument(
        "--every", type=_COUNT, default=10, metavar="N", help="lens: every N-th frame (10)"
    )
    ca.add_argument(
        "--pattern", default="9x6", help="lens: the board's inner corners, COLUMNSxROWS (9x6)"
    )
    ca.add_argument(
        "--square",
        type=_number(float, 0.001, 1),
        default=0.025,
        help="lens: the squares' side, m (0.025)",
    )


def _sim_parser(sub: argparse._SubParsersAction) -> None:
    si = sub.add_parser("sim", help="simulated parts on their own")
    si.add_argument("which", choices=("epuck",), help="epuck: serve one virtual e-puck")


def _soak_parser(sub: argparse._SubParsersAction) -> None:
    so = sub.add_parser("soak", help="many missions with random faults, and a table")
    so.add_argument("--missions", type=_COUNT, default=50, help="how many (50)")
    so.add_argument("--seed", type=_number(int, 0), default=0, help="draws the faults (0)")
    so.add_argument("--json", metavar="OUT", help="write every mission's row as JSON")


def _bench_parser(sub: argparse._SubParsersAction) -> None:
    be = sub.add_parser("bench", help="benchmarks, printed beside their peers")
    be.add_argument(
        "which",
        choices=(
            "planning",
            "mission",
            "motion",
            "camera",
            "auction",
            "tls",
            "recording",
            "arenas",
            "scale",
            "safety",
            "ros2",
            "history",
        ),
    )
    be.add_argument(
        "--against", metavar="REV", help="recording: also measure this git revision, side by side"
    )
    be.add_argument("--kills", type=_COUNT, default=10, help="mission: SIGKILLs to time (10)")
    be.add_argument("--json", metavar="OUT", help="write the figures as JSON")
    be.add_argument("--quick", action="store_true", help="fewer repeats and sizes (a smoke run)")
    be.add_argument("--plots", metavar="DIR", help="motion: write the trajectory figures here")
    be.add_argument(
        "--speed",
        type=_number(float, 0.5, 50),
        help="motion: world speed (15); safety: (5)",
    )
    be.add_argument(
        "--steps",
        type=_COUNT,
        help="motion: steps of the 7-agent run (15); scale: steps a run (40)",
    )
    be.add_argument(
        "--robots", metavar="N,N,…", help="scale: team sizes (3,6,12,20,50; processes to 12)"
    )
    be.add_argument(
        "--sides", metavar="N,N,…", help="scale: map sides (32,100,316,1000; processes to 316)"
    )
    be.add_argument(
        "--only",
        choices=("simulator", "missions", "processes"),
        help="scale: one of its three parts",
    )
    be.add_argument(
        "--whole", metavar="N,N,…", help="scale: whole missions' map sides (100,316; or 1000)"
    )
    be.add_argument(
        "--mode", choices=("coordinator", "auction"), help="scale: processes in one mode only"
    )
    be.add_argument(
        "--trials",
        type=_number(int, 1, 20),
        help="auction: exploration trials per team (4); arenas: trials per row, 1–20 (10); "
        "safety: missions (3); ros2, history: missions each way (3)",
    )
    be.add_argument(
        "--arenas", type=_COUNT, default=3, help="arenas: generated arenas per family (3)"
    )
    be.add_argument(
        "--seed", type=_number(int, 0), default=1000, help="arenas: the first seed (1000)"
    )
    be.add_argument(
        "--max-observers", type=_number(int, 1, 7), default=4, help="arenas: 1..N observers (4)"
    )
    be.add_argument("--max-steps", type=_COUNT, default=3000, help="arenas: per-run guard (3000)")
    be.add_argument(
        "--maps", metavar="DIR", help="arenas: the map files of DIR instead (teams from --seed)"
    )
    be.add_argument("--cell", type=_CELL, default=0.1, help="arenas: " + _CELL_HELP)
    be.add_argument(
        "--jobs", type=_number(int, 0), default=0, help="arenas: worker processes (0: per core)"
    )


def _maps_parser(sub: argparse._SubParsersAction) -> None:
    from sim.arenas import FAMILIES

    ma = sub.add_parser(
        "maps",
        help="maps: an arena we did not draw (generate), a map_server map in (import) or out "
        "(export)",
    )
    ma.add_argument("which", choices=("generate", "import", "export"))
    ma.add_argument(
        "file", nargs="?", help="import: the map_server MAP.yaml; export: our map file (MAP.txt)"
    )
    ma.add_argument("--family", choices=FAMILIES, help="generate: the arena's family")
    ma.add_argument("--seed", type=_number(int, 0), help="generate: draws the map")
    ma.add_argument("--rows", type=_COUNT, default=20, help="generate: the map's rows (20)")
    ma.add_argument("--cols", type=_COUNT, default=27, help="generate: the map's columns (27)")
    ma.add_argument("--cell", type=_CELL, default=0.1, help=_CELL_HELP)
    ma.add_argument(
        "--out",
        metavar="FILE",
        help="generate, import: write the map here (else print it); export: PREFIX of "
        "PREFIX.yaml and PREFIX.pgm",
    )


def _parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(
        prog="seeingeye", description="Multi-robot exploration with a blind agent."
    )
    top.add_argument("--version", action=_Version, help="the version (and git commit), then exit")
    sub = top.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in (
        _explore_parser,
        _plan_parser,
        _experiment_parser,
        _launch_parser,
        _certs_parser,
        _router_parser,
        _record_parser,
        _epuck_parser,
        _lab_parser,
        _camera_parser,
        _sim_parser,
        _soak_parser,
        _bench_parser,
        _maps_parser,
    ):
        add(sub)
    return top


#: What runs each command (with `which`, each record and bench verb): "module:function",
#: imported only when it is chosen, so the command line starts fast.
_RUNS = {
    "explore": "seeingeye.commands.explore:explore",
    "plan": "seeingeye.commands.plan:plan",
    "experiment": "seeingeye.commands.experiment:experiment",
    "launch": "seeingeye.commands.launch:launch",
    "epuck": "seeingeye.commands.epuck:epuck",
    "lab": "seeingeye.commands.lab:check",
    "certs": "seeingeye.commands.certs:certs",
    "router": "seeingeye.router:command",
    "soak": "seeingeye.commands.soak:soak",
    "sim": "seeingeye.commands.epuck:sim_epuck",
    "maps": "seeingeye.commands.maps:maps",
    ("record", "info"): "seeingeye.commands.record:info",
    ("record", "recover"): "seeingeye.commands.record:recover",
    ("record", "layout"): "seeingeye.commands.record:layout",
    ("record", "frame"): "seeingeye.commands.record:frame",
    ("record", "play"): "seeingeye.commands.play:play",
    ("record", "plot"): "seeingeye.commands.picture:plot",
    ("record", "video"): "seeingeye.commands.picture:video",
    ("record", "export"): "seeingeye.commands.export:export",
    ("camera", "calibrate"): "seeingeye.commands.camera:calibrate",
    ("camera", "lens"): "seeingeye.commands.lens:lens",
    ("bench", "planning"): "seeingeye.commands.bench:bench",
    ("bench", "mission"): "seeingeye.commands.bench_mission:bench_mission",
    ("bench", "motion"): "seeingeye.commands.bench_motion:bench_motion",
    ("bench", "camera"): "seeingeye.commands.bench_camera:bench_camera",
    ("bench", "auction"): "seeingeye.commands.bench_auction:bench_auction",
    ("bench", "tls"): "seeingeye.commands.bench_tls:bench_tls",
    ("bench", "recording"): "seeingeye.commands.bench_recording:bench_recording",
    ("bench", "arenas"): "seeingeye.commands.bench_arenas:bench_arenas",
    ("bench", "scale"): "seeingeye.commands.bench_scale:bench_scale",
    ("bench", "safety"): "seeingeye.commands.bench_safety:bench_safety",
    ("bench", "ros2"): "seeingeye.commands.bench_ros2:bench_ros2",
    ("bench", "history"): "seeingeye.commands.bench_history:bench_history",
}


def _runner(args: argparse.Namespace) -> Callable[[argparse.Namespace], int]:
    verbs = ("record", "bench", "camera")
    key = (args.command, args.which) if args.command in verbs else args.command
    module, name = _RUNS[key].split(":")
    return getattr(importlib.import_module(module), name)


#: the options each benchmark takes (the bench parser holds them all)
BENCH_OPTIONS = {
    "planning": {"json", "quick"},
    "mission": {"json", "kills"},
    "motion": {"json", "plots", "speed", "steps"},
    "camera": {"json", "quick", "seed"},
    "auction": {"json", "quick", "trials"},
    "tls": {"json", "quick"},
    "recording": {"json", "against"},
    "arenas": {
        "json",
        "arenas",
        "cell",
        "jobs",
        "maps",
        "max_observers",
        "max_steps",
        "plots",
        "seed",
        "trials",
    },
    "scale": {"json", "mode", "only", "plots", "quick", "robots", "sides", "steps", "whole"},
    "safety": {"json", "speed", "trials"},
    "ros2": {"json", "trials"},
    "history": {"json", "trials"},
}


def _bench_options(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """A benchmark given another's option says so, rather than taking it silently."""
    plain = vars(parser.parse_args(["bench", args.which]))
    given = sorted(
        k for k, v in vars(args).items() if k in plain and v != plain[k] and k != "which"
    )
    foreign = [k for k in given if k not in BENCH_OPTIONS[args.which]]
    if foreign:
        takes = ", ".join(f"--{o.replace('_', '-')}" for o in sorted(BENCH_OPTIONS[args.which]))
        raise InputError(
            f"bench {args.which} takes no --{foreign[0].replace('_', '-')} (its options: {takes})"
        )


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "bench":
            _bench_options(parser, args)
        return _runner(args)(args)
    except InputError as err:
        print(f"seeingeye: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("seeingeye: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `seeingeye record info F | head`: the reader has gone
        sys.stderr.close()
        return 0
