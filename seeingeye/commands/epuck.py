"""`seeingeye epuck`: the first thing to run on a newly paired robot; `seeingeye sim epuck`:
a virtual one to try it (or any other client) on.

    seeingeye sim epuck                       # prints the device path, serves until Ctrl-C
    seeingeye epuck --port /dev/pts/5 ping
    seeingeye epuck --port /dev/rfcomm0 drive --left 300 --right 300 --seconds 2
    seeingeye epuck --port /dev/rfcomm0 leds --ring on
    seeingeye epuck --port /dev/rfcomm0 stop
"""

from __future__ import annotations

import argparse
import logging
import select
import signal
import time

from agents.link import EpuckLink, LinkError
from base.errors import InputError

_STATE = {"off": 0, "on": 1, "toggle": 2}


def epuck(args: argparse.Namespace) -> int:
    logging.getLogger("link").setLevel(logging.ERROR)  # one line per mistake, below
    link = EpuckLink(args.port, timeout=args.timeout)
    if not link.connect(time.monotonic() + args.timeout * 4):
        raise InputError(f"cannot open {args.port}: {link.last_error}")
    try:
        return _run(link, args)
    except LinkError as err:
        raise InputError(f"{args.port}: {err}") from err
    finally:
        if args.action == "drive":
            try:
                link.stop()  # no watchdog on the robot: never leave it driving
            except LinkError:
                print(f"seeingeye: warning: could not stop the robot on {args.port}")
        link.close()


def _run(link: EpuckLink, args: argparse.Namespace) -> int:
    if args.action == "ping":
        t0 = time.perf_counter()
        version = link.version()
        rtt = 1e3 * (time.perf_counter() - t0)
        left, right = link.counters()
        print(
            f"{args.port}: {version[2:]} (round trip {rtt:.1f} ms), step counters {left}, {right}"
        )
    elif args.action == "stop":
        link.stop()
        print(f"{args.port}: stopped")
    elif args.action == "drive":
        before = link.counters()
        link.speed(args.left, args.right)
        print(f"{args.port}: driving at {link.speeds()} steps/s for {args.seconds:g} s")
        time.sleep(args.seconds)
        link.stop()
        after = link.counters()
        moved = [(a - b + 0x8000) % 0x10000 - 0x8000 for a, b in zip(after, before, strict=True)]
        print(f"{args.port}: stopped; the wheels made {moved[0]}, {moved[1]} steps")
    elif args.action == "leds":
        if args.ring is not None:
            link.led(8, _STATE[args.ring])
        if args.body is not None:
            link.body_led(_STATE[args.body])
        if args.front is not None:
            link.front_led(_STATE[args.front])
        print(f"{args.port}: LEDs set")
    return 0


def sim_epuck(args: argparse.Namespace) -> int:
    """Serve one virtual e-puck until Ctrl-C or SIGTERM; its wheels turn in real time."""
    from sim.ptys import EpuckPort

    port = EpuckPort()
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    print(f"virtual e-puck on {port.device}", flush=True)
    last = time.monotonic()
    try:
        while not stop:
            ready, _, _ = select.select([port], [], [], 0.05)
            now = time.monotonic()
            port.epuck.advance(now - last)
            last = now
            if ready:
                port.pump()
    except KeyboardInterrupt:
        pass
    finally:
        e = port.epuck
        print(
            f"served {e.commands} commands ({e.unknown} unknown); counters {e.counts}", flush=True
        )
        port.close()
    return 0
