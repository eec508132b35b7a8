"""`seeingeye maps generate`: an arena we did not draw (`sim.arenas`), as a map file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from base.errors import InputError
from base.grid import OBSTACLE
from base.mapfile import format_map
from sim.arenas import generate


def maps(args: argparse.Namespace) -> int:
    """Write the map of --family and --seed to --out, saying so on stderr, or print it."""
    try:
        grid = generate(args.family, args.seed, (args.rows, args.cols))
    except ValueError as err:  # a too small shape, or a seed whose draws all failed
        raise InputError(str(err)) from err
    text = "\n".join(format_map(grid)) + "\n"
    if args.out is None:
        sys.stdout.write(text)
        return 0
    try:
        Path(args.out).write_text(text, encoding="utf-8")
    except OSError as err:
        raise InputError(f"{args.out}: cannot write: {err.strerror or err}") from err
    share = np.count_nonzero(grid == OBSTACLE) / grid.size
    rows, cols = grid.shape
    print(
        f"wrote {args.out}: {args.family} arena, seed {args.seed}, {rows} × {cols}, "
        f"{share:.0%} obstacles",
        file=sys.stderr,
    )
    return 0
