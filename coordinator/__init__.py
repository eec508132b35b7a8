"""The coordinator: frontiers, exploration (C, NC, EB), the actor (MA, NMA), path planning.

Everything here is a pure function of arrays, so the step simulator and the coordinator
process run the very same code.
"""
