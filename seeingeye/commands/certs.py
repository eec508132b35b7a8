"""`seeingeye certs OUT --launch FILE | --names a,b`: a team's CA and one key pair per process.

The folder is what a launch file's `[security] certs = "OUT"` names. A CA already in OUT is
kept, so a robot added later gets a certificate the others trust; keep `ca.key` off the robots.
"""

from __future__ import annotations

import argparse
import datetime
from pathlib import Path

from base.errors import InputError
from base.launchfile import _ID, load
from base.security import expiry, make_certs, team_names


def certs(args: argparse.Namespace) -> int:
    if args.launch:
        config = load(args.launch)
        names = team_names(
            [r.id for r in config.robots],
            camera=config.camera != "perfect",
            routers=config.routers,
            bridge=bool(config.ros2),
        )
        addresses = [h.address for h in config.hosts]
    else:
        names = [n.strip() for n in args.names.split(",") if n.strip()]
        bad = [n for n in names if not _ID.fullmatch(n)]
        if not names or bad:
            raise InputError(f"--names: {bad[0] if bad else 'none'} is not a name (a robot id)")
        addresses = []
    addresses += args.address
    out = Path(args.out)
    try:
        written = make_certs(out, names, days=args.days, addresses=addresses)
    except OSError as err:
        raise InputError(f"{out}: cannot write: {err.strerror or err}") from err
    until = expiry(out / f"{names[0]}.pem")
    asked = datetime.datetime.now(datetime.UTC) + datetime.timedelta(days=args.days, minutes=-5)
    cut = ", cut to the kept CA's expiry (a new CA: an empty folder)" if until < asked else ""
    print(f"{out}: {len(written)} files, certificates for {', '.join(names)}")
    print(f"valid until {until:%Y-%m-%d %H:%M} UTC{cut}")
    print(f"keep {out / 'ca.key'} safe: with it anyone can make a team member")
    return 0
