"""Map files: one text line per row k, one character per column j.

`#` obstacle, `.` free, `?` unknown. The first line is row k = 1. (A map_server map, a
`.yaml`, is read by `base.mapserver.load_map`, which reads ours too.)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from base.errors import MapError
from base.grid import FREE, OBSTACLE, UNKNOWN

_STATE_OF = {"#": OBSTACLE, ".": FREE, "?": UNKNOWN}
_CHAR_OF = {state: char for char, state in _STATE_OF.items()}


def parse_map(text: str, source: str = "<map>") -> np.ndarray:
    """Parse map text into an int8 grid; raise MapError naming source and line."""
    lines = text.split("\n")  # not splitlines: a form feed is a bad character on its own line
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise MapError(source, None, "the map is empty")
    width = len(lines[0].rstrip("\r"))
    grid = np.empty((len(lines), width), dtype=np.int8)
    for number, raw in enumerate(lines, start=1):
        line = raw.rstrip("\r")
        if not line:
            raise MapError(source, number, "empty row inside the map")
        if len(line) != width:
            raise MapError(
                source, number, f"row has {len(line)} columns, the first row has {width}"
            )
        for column, char in enumerate(line, start=1):
            state = _STATE_OF.get(char)
            if state is None:
                raise MapError(
                    source, number, f"column {column}: unknown character {char!r} (use # . ?)"
                )
            grid[number - 1, column - 1] = state
    return grid


def read_map(path: str | Path) -> np.ndarray:
    """Read a map file; a missing or unreadable file is a MapError too (a map_server `.yaml`
    is `base.mapserver.load_map`'s)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
        raise MapError(str(path), None, f"cannot read: {reason}") from err
    return parse_map(text, str(path))


def format_map(grid: np.ndarray) -> list[str]:
    """The map-file lines of a grid (the inverse of parse_map)."""
    return ["".join(_CHAR_OF[int(v)] for v in row) for row in grid]
