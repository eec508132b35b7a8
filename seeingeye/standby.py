"""A process started before it is needed, to stand in for one that dies: `python -m
seeingeye.standby` imports what the mission's processes import (numpy, SciPy, OpenCV, Zenoh and
our packages: a second and a half), then waits for one line on its stdin — a JSON list, the
module and arguments of the process to become (`["agents", "--id", "obs1", …]`) — and becomes
it, as `python -m` would have run it. The launcher keeps one ready (`launch.Supervisor`) and
hands it the next process it restarts, so a restart costs no imports. An empty line or the
end of stdin (the launcher gone): it exits 0, having stood in for nobody.
"""

from __future__ import annotations

import importlib
import json
import runpy
import sys

# what the processes import: the agent (and its auction peer), the coordinator, the camera,
# the recorder, the world and the router
PRELOAD = (
    "agents.agent",
    "agents.peer",
    "coordinator.process",
    "camera_gps.process",
    "seeingeye.recorder",
    "seeingeye.router",
    "sim.world",
)


def main() -> int:
    for name in PRELOAD:
        importlib.import_module(name)
    line = sys.stdin.readline()
    if not line.strip():
        return 0
    module, *args = json.loads(line)
    sys.argv = [module, *args]
    runpy.run_module(module, run_name="__main__", alter_sys=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
