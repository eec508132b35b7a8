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


CORE_ALGORITHMS = ["planning", "exploration", "actor", "step", "mission", "peer_step", "cp"]
CORE_ALGORITHMS += ["tours", "incremental", "algorithm", "paper_rules", "cp_rules"]
#: the pure core: the model, the planners, the algorithms, the mission loop, the bounds and the
#: simulated robots' own rules; none of it does I/O or talks to the outside world
PURE_CORE = [
    "base/grid.py",
    "base/policy.py",
    "base/scenario.py",
    "base/messages.py",
    "base/epuck.py",
    "base/floor.py",
    "base/plugins.py",
    "base/world_kinds.py",
    "base/errors.py",
    "base/assignment.py",
    "base/mapstream.py",
    *(f"coordinator/{name}.py" for name in CORE_ALGORITHMS),
    "sim/bounds.py",
    "sim/arenas.py",
    "sim/stepsim.py",
    "sim/experiments.py",
    "sim/deploy.py",
    "sim/radio.py",
    "sim/firmware.py",
    "sim/physics.py",
]
#: what talks to the outside world: the bus, images and cameras, serial ports, certificates,
#: recordings, ROS 2
OUTSIDE = {"zenoh", "cv2", "serial", "cryptography", "foxglove", "mcap", "rosbags", "yaml"}


def reaches(path: Path, seen: set[Path] | None = None) -> set[str]:
    """The top-level packages a module imports, and those the modules of ours it imports do,
    down the whole chain (imports inside functions too)."""
    seen = set() if seen is None else seen
    seen.add(path)
    tops = imported(path.read_text(encoding="utf-8"))
    source = ast.parse(path.read_text(encoding="utf-8"))
    ours = {
        node.module for node in ast.walk(source)
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] in FLOORS
    }  # fmt: skip
    for module in ours:
        target = ROOT / (module.replace(".", "/") + ".py")
        if target.exists() and target not in seen:
            tops |= reaches(target, seen)
    return tops


def test_the_pure_core_imports_nothing_that_talks_to_the_outside_world():
    wrong = {name: sorted(reaches(ROOT / name) & OUTSIDE) for name in PURE_CORE}
    assert {name: bad for name, bad in wrong.items() if bad} == {}


def test_the_outside_check_sees_a_chain():
    assert "zenoh" in reaches(ROOT / "coordinator" / "referee.py")  # the referee talks on the bus
    assert "cv2" in reaches(ROOT / "camera_gps" / "detect.py")


def test_every_module_the_architecture_names_exists():
    """docs/ARCHITECTURE.md is the truth about the code: each `name.py` (or `dir/name.py`) it
    names is a module of ours."""
    import re

    text = (ROOT / "docs" / "ARCHITECTURE.md").read_text(encoding="utf-8")
    named = set(re.findall(r"`((?:[\w]+/)*[\w]+\.py)`", text))
    ours = [p.relative_to(ROOT).as_posix() for p in ROOT.rglob("*.py") if ".venv" not in p.parts]
    missing = sorted(n for n in named if not any(o == n or o.endswith("/" + n) for o in ours))
    assert len(named) > 60 and missing == []
