"""`seeingeye explore`: one run of the step simulator, summarised, optionally as JSON."""

from __future__ import annotations

import argparse

from base.errors import InputError
from base.files import write_json
from base.grid import cell_label, parse_cell, parse_cells
from base.mapserver import load_map
from base.policy import Policy
from base.scenario import Scenario
from coordinator.mission import run_json
from seeingeye.commands.output import draw
from sim.stepsim import REACHED, run


def scenario_from(args: argparse.Namespace) -> Scenario:
    truth = load_map(args.map, args.cell)
    if args.starts == "team":  # deployed together from a seeded free cell (`sim.deploy`)
        from sim.deploy import team_starts

        if args.goal or args.actor_start:
            raise InputError(
                "--starts team places the actor and its goal: leave out --goal, --actor-start"
            )
        team = team_starts(truth, args.observers or 3, args.seed, actor=bool(args.actor))
        return Scenario(truth, team.observers, team.actor, team.goal, name=args.map).check()
    if args.starts:
        observers = tuple(parse_cells(args.starts))
        if args.observers not in (None, len(observers)):
            raise InputError(
                f"--observers {args.observers} but --starts gives {len(observers)} cells"
            )
    else:
        count = args.observers or 3
        observers = tuple((1 + 2 * i, 1) for i in range(1, count + 1))
    actor = goal = None
    if args.actor:
        if not args.goal or not args.actor_start:
            raise InputError("--actor needs --goal K,J and --actor-start K,J")
        goal, actor = parse_cell(args.goal), parse_cell(args.actor_start)
    elif args.goal or args.actor_start:
        raise InputError("--goal and --actor-start need --actor MA|NMA")
    return Scenario(truth, observers, actor, goal, name=args.map).check()


def explore(args: argparse.Namespace) -> int:
    scenario = scenario_from(args)
    policy = Policy(
        algorithm=args.algorithm,
        alpha=args.alpha,
        penalty=args.penalty,
        actor=args.actor or "MA",
        method=args.method,
        give_way=not args.no_give_way,
        escape=args.escape,
    )
    result = run(scenario, policy, max_steps=args.max_steps)
    marks = {cell: str(i % 10) for i, cell in enumerate(result.positions[-1].values(), 1)}
    if scenario.actor is not None:
        marks[result.positions[-1]["actor"]] = "A"
        assert scenario.goal is not None
        marks.setdefault(scenario.goal, "G")
    print(draw(result.known, marks))
    line = (
        f"{args.algorithm} with {len(scenario.observers)} observer(s) on {args.map}: "
        f"{result.status} after {result.steps} steps, η = {result.eta[-1]:.1f} %, "
        f"η(50) = {result.eta_at(50):.1f} %"
    )
    if scenario.actor is not None:
        assert scenario.goal is not None
        line += (
            f"; actor ({args.actor}) {cell_label(scenario.actor)} → {cell_label(scenario.goal)}:"
            f" NA = {result.steps if result.status == REACHED else '–'}, "
            f"PA = {result.actor_moves}"
        )
    print(line)
    if args.json:
        write_json(args.json, run_json(result, scenario.actor is not None))
    ok = result.status == REACHED if scenario.actor is not None else result.status == "explored"
    return 0 if ok else 1
