"""One process per robot, observer or actor (the distributed system, issue 3): not built yet.

Nothing here runs today; the step simulator in `sim/` moves robots in-process.
"""
