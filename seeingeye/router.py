"""A Zenoh router for a run's processes to meet at, where the lab's network wants one hub:

    python -m seeingeye.router --listen tcp/0.0.0.0:7447 [--security run.security.json]
                               [--namespace NS]

It is a Zenoh session in router mode (the `zenohd` daemon cannot be installed here), with the
bus's settings: no multicast scouting, TLS and the run's access rules when given a security
file (the router then applies the rules to what it forwards). `--print-config` prints the
same settings as a JSON5 file for a real `zenohd -c FILE`. It runs until SIGTERM or Ctrl-C.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading

from base import logs
from base.errors import InputError
from base.logs import logger
from base.security import from_arg

log = logger("router")


def nested(flat: dict[str, object]) -> dict:
    """`{"a/b": 1}` → `{"a": {"b": 1}}`: the bus's settings as one configuration file."""
    out: dict = {}
    for path, value in flat.items():
        *parents, last = path.split("/")
        node = out
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = value
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The router's options, for `python -m seeingeye.router` and `seeingeye router` alike."""
    parser.add_argument("--listen", default="tcp/0.0.0.0:7447", help="where (tcp/0.0.0.0:7447)")
    parser.add_argument(
        "--connect", action="append", default=[], help="another router to link to (repeatable)"
    )
    parser.add_argument("--name", default="router", help="its name in the team (router)")
    parser.add_argument("--security", help="a run's security file: TLS and access rules")
    parser.add_argument("--namespace", default="", help="the run's namespace (for the rules)")
    parser.add_argument("--print-config", action="store_true", help="print it as a zenohd config")


def command(args: argparse.Namespace) -> int:
    """`seeingeye router`: its log lines in the processes' shape, then serve."""
    logs.setup("router", args.log_level)
    return serve(args)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m seeingeye.router")
    add_arguments(parser)
    logs.add_argument(parser)
    try:
        return command(parser.parse_args(argv))
    except InputError as err:
        print(f"router: {err}", file=sys.stderr)
        return 2


def serve(args: argparse.Namespace) -> int:
    """Run the router (or print its zenohd config) until SIGTERM or Ctrl-C."""
    import zenoh  # here, not at the top: `seeingeye --help` builds this module's options

    from base.bus import config, settings

    security = from_arg(args.security, args.name)
    if security is not None and not args.namespace:
        raise InputError("access rules are per run: give --namespace too")
    flat = settings(
        args.listen, args.connect, mode="router", security=security, namespace=args.namespace
    )
    if args.print_config:
        print(json.dumps(nested(flat), indent=2))
        return 0
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    try:
        session = zenoh.open(config(flat))
    except zenoh.ZError as err:
        raise InputError(f"cannot listen on {args.listen}: {err}") from err
    try:
        where = flat["listen/endpoints"][0]  # type: ignore[index]
        print(f"router {session.info.zid()} listening on {where}", flush=True)
        stop.wait()
    finally:
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
