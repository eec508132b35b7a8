"""`seeingeye plan`: one shortest path, its cost, and the map with the path drawn on it."""

from __future__ import annotations

import argparse
import json

from base.errors import InputError
from base.grid import FREE, cell_label, inside, parse_cell
from base.mapserver import load_map
from coordinator.planning import shortest_path
from seeingeye.commands.output import draw


def plan(args: argparse.Namespace) -> int:
    known = load_map(args.map, args.cell)
    start, goal = parse_cell(args.start), parse_cell(args.goal)
    for what, cell in (("--from", start), ("--to", goal)):
        if not inside(known.shape, cell):
            rows, cols = known.shape
            raise InputError(
                f"{args.map}: {what} {cell_label(cell)} is outside the {rows} × {cols} map"
            )
        if known[cell] != FREE:
            raise InputError(f"{args.map}: {what} {cell_label(cell)} is not an explored free cell")
    path = shortest_path(known, start, goal, role=args.role, method=args.method)
    if args.json:
        print(
            json.dumps(
                {
                    "from": [start[0] + 1, start[1] + 1],
                    "to": [goal[0] + 1, goal[1] + 1],
                    "role": args.role,
                    "method": args.method,
                    "cost": None if path is None else path.cost,
                    "cells": None if path is None else [[r + 1, c + 1] for r, c in path.cells],
                }
            )
        )
        return 0 if path is not None else 1
    marks = {} if path is None else {cell: "*" for cell in path.cells}
    marks[start], marks[goal] = "S", "G"
    print(draw(known, marks))
    if path is None:
        print(f"no path from {cell_label(start)} to {cell_label(goal)} for the {args.role}")
        return 1
    print(
        f"{args.role} path {cell_label(start)} → {cell_label(goal)}: "
        f"{len(path.cells) - 1} moves, cost {path.cost:g} ({args.method})"
    )
    return 0
