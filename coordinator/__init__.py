"""The coordinator: frontiers, exploration (C, NC, EB), the actor (MA, NMA), path planning and
the mission loop, pure functions of arrays that the step simulator and the processes share;
and the coordinator process that runs the loop over the bus (`process.py`, `referee.py`).
"""
