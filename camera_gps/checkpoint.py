"""What a camera process started again mid-mission takes up: the empty-floor frame and the map
it saw at the first start (the floor is never empty again once the robots are on it), and
every robot's last pose. The launcher names the file (`--checkpoint`); the tracks are
rewritten a few times a step, whole or not at all."""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from base.logs import logger
from camera_gps.detect import Pose2

log = logger("camera")


@dataclass(frozen=True)
class Saved:
    empty: np.ndarray
    rows: list[str]
    tracks: dict[str, Pose2]
    stamp: float  # wall seconds since the epoch, when the tracks were written


class Checkpoint:
    """`PATH` holds the map and the tracks (JSON), `PATH.empty.npy` the empty floor."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.floor = self.path.with_name(self.path.name + ".empty.npy")
        self.rows: list[str] = []

    def start(self, empty: np.ndarray, rows: list[str]) -> None:
        """The first start's floor and map."""
        part = self.floor.with_name(self.floor.name + ".part.npy")
        np.save(part, empty)
        os.replace(part, self.floor)
        self.rows = rows
        self.save({})

    def save(self, tracks: dict[str, Pose2]) -> None:
        body = {"rows": self.rows, "tracks": {r: list(p) for r, p in tracks.items()}}
        part = self.path.with_name(self.path.name + ".part")
        part.write_text(json.dumps({**body, "stamp": time.time()}), encoding="utf-8")
        os.replace(part, self.path)

    def load(self) -> Saved | None:
        """A predecessor's state, or None (none: a first start; unreadable: said, then a
        first start)."""
        if not self.path.exists():
            return None
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
            empty = np.load(self.floor)
            tracks = {
                str(r): (float(p[0]), float(p[1]), float(p[2])) for r, p in data["tracks"].items()
            }
            saved = Saved(empty, [str(row) for row in data["rows"]], tracks, float(data["stamp"]))
        except (OSError, ValueError, KeyError, TypeError, IndexError) as err:
            log.warning("cannot take up %s (%s): starting afresh", self.path, err)
            return None
        self.rows = saved.rows
        return saved
