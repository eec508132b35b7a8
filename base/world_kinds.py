"""The kinds of simulated world, one row each, as the launch file's `world` names them; a
name of the form "module:attribute" is a kind too (a plug-in: a `WorldKind` there).

A kind says whether its robots turn wheels behind serial links (then each robot's agent
drives one through its port, the launcher's brakes can stop it, the camera may render it,
and the control clock must be one the DFL loop keeps) and which function runs the world
process: `sim.world` calls it with the bus, the checked config, the folder of the virtual
e-pucks' ports and the mission's end, after serving the true map. A new kind is a module
with such a function and a row here (or its place in the launch file).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

from base.plugins import is_place, load


@dataclass(frozen=True)
class WorldKind:
    name: str
    meaning: str
    #: the robots are e-pucks (virtual behind pseudo-terminals, or real) driven through a link
    wheels: bool
    #: "module:function" the world process runs: (bus, config, links folder, ended) -> None
    runs: str


WORLDS: dict[str, WorldKind] = {
    kind.name: kind
    for kind in (
        WorldKind(
            "physics", "virtual e-pucks, wheels and DFL", wheels=True,
            runs="sim.physics_world:run_physics",
        ),
        WorldKind("grid", "cell hops", wheels=False, runs="sim.world:run_grid"),
    )
}  # fmt: skip


@cache
def world_kind(name: str) -> WorldKind:
    """The world kind `name`: its row, or the `WorldKind` at a plug-in's "module:attribute";
    ValueError saying why there is none."""
    if name in WORLDS:
        return WORLDS[name]
    if not is_place(name):
        known = ", ".join(WORLDS)
        raise ValueError(
            f"world must be one of {known} or a plug-in 'module:attribute', not {name!r}"
        )
    kind = load(name, f"world {name!r}")
    if not isinstance(kind, WorldKind):
        what = type(kind).__name__
        raise ValueError(f"world {name!r} is a {what}, not a base.world_kinds.WorldKind")
    if not is_place(kind.runs) or not callable(load(kind.runs, f"world {name!r}")):
        raise ValueError(f"world {name!r} runs {kind.runs!r}, not a 'module:function'")
    return kind
