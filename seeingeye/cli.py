"""The `seeingeye` command line: parse, run one command, turn user mistakes into one line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from seeingeye.errors import InputError

MAPS = Path(__file__).resolve().parent.parent / "maps"
DEFAULT_MAP = MAPS / "navlab.txt"
_NO_GIVE_WAY = "the paper's rules only: the actor never steps aside, nor observers for it"


def _parser() -> argparse.ArgumentParser:
    from coordinator.planning import METHODS
    from coordinator.step import ALGORITHMS

    top = argparse.ArgumentParser(
        prog="seeingeye", description="Multi-robot exploration with a blind agent."
    )
    sub = top.add_subparsers(dest="command", required=True, metavar="COMMAND")

    ex = sub.add_parser("explore", help="one run of the step simulator")
    ex.add_argument("--map", required=True, help="map file (# obstacle, . free)")
    ex.add_argument("--observers", type=int, default=3, help="number of observers (3)")
    ex.add_argument("--algorithm", choices=ALGORITHMS, default="C")
    ex.add_argument("--alpha", type=float, default=30.0, help="C's distance weight α (30)")
    ex.add_argument("--penalty", type=float, default=1.0, help="EB's penalty per visit (1)")
    ex.add_argument("--actor", choices=("MA", "NMA"), help="add the blind actor with this policy")
    ex.add_argument("--goal", help="the actor's goal K,J (1-based)")
    ex.add_argument("--actor-start", help="the actor's start K,J")
    ex.add_argument(
        "--starts", help='observers\' starts "K,J;K,J;..." (default: ⟨2+2i, 2⟩, i = 1..N)'
    )
    ex.add_argument("--method", choices=METHODS, default="auto", help="path planner (auto)")
    ex.add_argument("--no-give-way", action="store_true", help=_NO_GIVE_WAY)
    ex.add_argument("--max-steps", type=int, default=5000, help="stop after this many steps")
    ex.add_argument("--json", metavar="OUT", help="write the run as JSON")

    pl = sub.add_parser("plan", help="one shortest path, drawn on the map")
    pl.add_argument("--map", required=True, help="map file (# . and ? for unknown)")
    pl.add_argument("--from", dest="start", required=True, help="start K,J")
    pl.add_argument("--to", dest="goal", required=True, help="goal K,J")
    pl.add_argument("--role", choices=("observer", "actor"), default="observer")
    pl.add_argument("--method", choices=METHODS, default="auto")
    pl.add_argument("--json", action="store_true", help="print the result as JSON")

    xp = sub.add_parser("experiment", help="the paper's experiments, beside its tables")
    xp.add_argument("which", choices=("exploration", "actor"))
    xp.add_argument("--map", default=str(DEFAULT_MAP), help="map file (maps/navlab.txt)")
    xp.add_argument("--trials", type=int, default=20, help="trials per row, 1–20 (20)")
    xp.add_argument("--max-observers", type=int, default=4, help="rows for 1..N observers (4)")
    xp.add_argument("--max-steps", type=int, default=3000, help="per-run step guard (3000)")
    xp.add_argument("--no-give-way", action="store_true", help=_NO_GIVE_WAY)
    xp.add_argument("--jobs", type=int, default=0, help="worker processes (0: one per core)")
    xp.add_argument("--json", metavar="OUT", help="write the rows as JSON")
    xp.add_argument("--plot", metavar="DIR", help="write η(n) and γ(n) PNGs (exploration)")

    be = sub.add_parser("bench", help="benchmarks, printed beside their peers")
    be.add_argument("which", choices=("planning",))
    be.add_argument("--json", metavar="OUT", help="write the figures as JSON")
    be.add_argument("--quick", action="store_true", help="fewer repeats and sizes (a smoke run)")
    return top


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "explore":
            from seeingeye.commands.explore import explore

            return explore(args)
        if args.command == "plan":
            from seeingeye.commands.plan import plan

            return plan(args)
        if args.command == "experiment":
            from seeingeye.commands.experiment import experiment

            return experiment(args)
        from seeingeye.commands.bench import bench

        return bench(args)
    except InputError as err:
        print(f"seeingeye: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("seeingeye: interrupted", file=sys.stderr)
        return 130
