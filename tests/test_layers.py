"""Imports only point down: each package imports only packages on lower floors (and itself).

    base          the ground floor: grid, maps, geometry, policy, messages, bus, launch files
    coordinator   the algorithms: planning, exploration, the actor, the mission loop
    sim           the world when no lab is at hand: physics, virtual e-pucks, rendered frames
    agents, camera_gps   the robots' and the camera's processes (not each other)
    seeingeye     the command line, the launcher, the recorder, the live view, the benchmarks

Nothing but the tests imports `seeingeye`.
"""

from __future__ import annotations

import ast
from pathlib import Path

from conftest import ROOT

FLOORS = {"base": 0, "coordinator": 1, "sim": 2, "agents": 3, "camera_gps": 3, "seeingeye": 4}


def imported(source: str) -> set[str]:
    """The top-level packages a module's source imports (absolute imports only)."""
    tops = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            tops.add(node.module.split(".")[0])
        elif isinstance(node, ast.Import):
            tops |= {alias.name.split(".")[0] for alias in node.names}
    return tops


def upward(package: str, source: str) -> set[str]:
    """Our packages that a module of `package` imports although they are not below it."""
    floor = FLOORS[package]
    return {
        top for top in imported(source) & FLOORS.keys() if top != package and FLOORS[top] >= floor
    }


def test_every_import_of_every_package_points_down():
    wrong = {}
    for package in FLOORS:
        for path in sorted((ROOT / package).rglob("*.py")):
            if bad := upward(package, path.read_text(encoding="utf-8")):
                wrong[str(Path(path).relative_to(ROOT))] = sorted(bad)
    assert wrong == {}


def test_the_check_sees_an_import_that_points_up_or_sideways():
    assert upward("base", "from coordinator.step import plan_step\n") == {"coordinator"}
    assert upward("sim", "import seeingeye.cli\n") == {"seeingeye"}
    assert upward("agents", "from camera_gps import detect\n") == {"camera_gps"}
    assert upward("camera_gps", "from sim.camera import Renderer\nimport numpy\n") == set()
    assert upward("coordinator", "def f():\n    from base.grid import Cell\n") == set()
