"""The one error family a user can cause: bad files, bad cells, bad scenarios."""

from __future__ import annotations


class InputError(Exception):
    """A user mistake; the command line prints it as one line and exits with status 2."""


class MapError(InputError):
    """A map file (or map text) that cannot be read; says which file and line."""

    def __init__(self, source: str, line: int | None, reason: str) -> None:
        where = f"{source}:{line}" if line is not None else source
        super().__init__(f"{where}: {reason}")
        self.source = source
        self.line = line
        self.reason = reason


class ScenarioError(InputError):
    """Robots, goal or parameters that do not fit the map."""


#: the exit status of a process that stopped writing because its disk filled (the recorder)
DISK_FULL = 5
