"""`seeingeye maps generate|import|export`: an arena we did not draw (`sim.arenas`) as a map
file; a map_server map (YAML + PGM/PNG, `base.mapserver`) as ours; ours as a map_server pair."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from base.errors import InputError
from base.grid import OBSTACLE
from base.mapfile import format_map
from base.mapserver import load_map
from sim.arenas import generate


def _write(grid: np.ndarray, out: str | None) -> bool:
    """The map file to `out`, or printed; True when written to a file."""
    text = "\n".join(format_map(grid)) + "\n"
    if out is None:
        sys.stdout.write(text)
        return False
    try:
        Path(out).write_text(text, encoding="utf-8")
    except OSError as err:
        raise InputError(f"{out}: cannot write: {err.strerror or err}") from err
    return True


def maps(args: argparse.Namespace) -> int:
    if args.which == "import":
        return import_map(args)
    if args.which == "export":
        return export_map(args)
    if args.family is None or args.seed is None:
        raise InputError("maps generate: say which arena: --family F --seed S")
    try:
        grid = generate(args.family, args.seed, (args.rows, args.cols))
    except ValueError as err:  # a too small shape, or a seed whose draws all failed
        raise InputError(str(err)) from err
    if _write(grid, args.out):
        share = np.count_nonzero(grid == OBSTACLE) / grid.size
        rows, cols = grid.shape
        print(
            f"wrote {args.out}: {args.family} arena, seed {args.seed}, {rows} × {cols}, "
            f"{share:.0%} obstacles",
            file=sys.stderr,
        )
    return 0


def import_map(args: argparse.Namespace) -> int:
    """A map_server pair as our map file; what the import did in one line (on stderr)."""
    from base.mapserver import import_map_server

    if not args.file:
        raise InputError("maps import: name the map_server MAP.yaml")
    imported = import_map_server(args.file, args.cell)
    written = _write(imported.grid, args.out)
    print(imported.summary(args.file) + (f"; wrote {args.out}" if written else ""), file=sys.stderr)
    return 0


def export_map(args: argparse.Namespace) -> int:
    """Our map file as the pair map_server and Nav2 load: PREFIX.yaml and PREFIX.pgm."""
    from base.mapserver import export_map_server

    if not args.file or not args.out:
        raise InputError("maps export: name our map file and --out PREFIX")
    grid = load_map(args.file, args.cell)
    try:
        written = export_map_server(grid, args.out, args.cell)
    except OSError as err:
        raise InputError(f"{args.out}: cannot write: {err}") from err
    rows, cols = grid.shape
    print(
        f"wrote {written[0]} and {written[1].name}: {rows} × {cols} cells of {args.cell:g} m, "
        "for map_server and Nav2 (ros2 run nav2_map_server map_server --ros-args "
        f"-p yaml_filename:={written[0]})"
    )
    return 0
