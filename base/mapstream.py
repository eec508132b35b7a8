"""The known map on the bus as a stream: keyframes, and between them the cells that changed.

A step's `KnownMap` is either a keyframe (every cell, row by row) or a delta (the cells whose
state changed since the message before it: flat indices, row × cols + col, and new states).
States are map-file characters (`#` obstacle, `.` free, `?` unknown), so a delta's bytes grow
with what the robots saw that step, not with the map. A keyframe comes every `KEYFRAME_EVERY`
messages and first of all, so a subscriber that joins late (or a replay started anywhere) has
the whole map within one keyframe period.

`MapStream` makes the messages (the coordinator's side); `MapFollower` rebuilds the map from
them (the recorder's, the pictures'): a delta applies only on the message it follows, from the
same stream (`origin`: a restarted coordinator, or another auction peer speaking for the team,
starts a stream of its own with a keyframe); after a gap the follower waits for the next
keyframe. Both are pure: no I/O, no clock.
"""

from __future__ import annotations

import numpy as np

from base.grid import FREE, OBSTACLE, UNKNOWN
from base.messages import KnownMap

KEYFRAME_EVERY = 20  # messages (steps): how late a late subscriber sees the whole map

_CHARS = np.frombuffer(b"?.#", np.uint8)  # indexed by state + 1: UNKNOWN, FREE, OBSTACLE
_STATES = np.full(256, -2, np.int8)  # -2: not a map character
_STATES[_CHARS] = (UNKNOWN, FREE, OBSTACLE)


def as_chars(states: np.ndarray) -> str:
    """States (−1, 0, 1) as map-file characters, one a cell, in the array's order."""
    return _CHARS[states.ravel().astype(np.intp) + 1].tobytes().decode("ascii")


def as_states(chars: str) -> np.ndarray:
    """Map-file characters as states (int8), or ValueError for any other character."""
    try:
        codes = np.frombuffer(chars.encode("ascii"), np.uint8)
    except UnicodeEncodeError as err:
        raise ValueError(f"not a map character at {err.start}") from None
    states = _STATES[codes]
    if states.size and states.min() < UNKNOWN:
        raise ValueError(f"not a map character: {chars[int(np.argmin(states))]!r}")
    return states


class MapStream:
    """The messages of one stream: a keyframe first and every `every` messages, deltas between."""

    def __init__(self, origin: str, every: int = KEYFRAME_EVERY) -> None:
        self.origin = origin
        self.every = every
        self.seq = -1
        self.step = -1
        self.last: np.ndarray | None = None

    def message(self, step: int, known: np.ndarray) -> KnownMap:
        """The step's message for `known` (copied: the caller may change it afterwards). A
        keyframe too when steps were skipped (an auction peer speaks for the team again)."""
        self.seq += 1
        rows, cols = known.shape
        flat = known.ravel()
        resumed = step != self.step + 1
        self.step = step
        if (
            self.last is None
            or self.last.shape != flat.shape
            or self.seq % self.every == 0
            or resumed
        ):
            message = KnownMap(step, self.origin, self.seq, rows, cols, True, [], as_chars(flat))
        else:
            changed = np.flatnonzero(flat != self.last)
            message = KnownMap(
                step, self.origin, self.seq, rows, cols, False, changed.tolist(),
                as_chars(flat[changed]),
            )  # fmt: skip
        self.last = flat.copy()
        return message


class MapFollower:
    """The known map rebuilt from a stream's messages, in the order they were sent.

    `take` gives the map after each message, or None while there is none to give (joined
    mid-stream, or after a gap, until the next keyframe). Malformed messages are refused and
    counted (`refused`), gaps too (`gaps`); a repeat of the last message changes nothing."""

    def __init__(self) -> None:
        self.known: np.ndarray | None = None
        self.origin: str | None = None
        self.seq = -1
        self.step = -1
        self.gaps = 0
        self.refused = 0

    def take(self, message: KnownMap) -> np.ndarray | None:
        if message.rows < 1 or message.cols < 1:
            self.refused += 1
            return None
        if message.keyframe:
            try:
                states = as_states(message.states)
            except ValueError:
                self.refused += 1
                return None
            if states.size != message.rows * message.cols or message.cells:
                self.refused += 1
                return None
            self.known = states.reshape(message.rows, message.cols)
            return self._at(message)
        if self.known is None or message.origin != self.origin:
            return None  # no keyframe of this stream yet
        if message.seq == self.seq:
            return self.known  # a repeat
        if message.seq != self.seq + 1 or self.known.shape != (message.rows, message.cols):
            self.gaps += 1
            self.known = None  # wait for the next keyframe
            return None
        try:
            states = as_states(message.states)
        except ValueError:
            self.refused += 1
            return None
        cells = np.asarray(message.cells, dtype=np.int64)
        if len(cells) != len(states) or (
            cells.size and (cells.min() < 0 or cells.max() >= self.known.size)
        ):
            self.refused += 1
            return None
        known = self.known.copy()  # the map given for the message before stays as it was
        known.ravel()[cells] = states
        self.known = known
        return self._at(message)

    def _at(self, message: KnownMap) -> np.ndarray:
        self.origin, self.seq, self.step = message.origin, message.seq, message.step
        assert self.known is not None
        return self.known
