"""Files the processes and commands write for people and programs: JSON results."""

from __future__ import annotations

import json
from pathlib import Path

from base.errors import InputError


def write_json(path: str, data: object) -> None:
    """Write JSON, creating the folder; an unwritable path is a user error."""
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    except OSError as err:
        raise InputError(f"{path}: cannot write: {err.strerror or err}") from err
