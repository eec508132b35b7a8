"""What the recorder missed, got back, or lost for good.

Every publisher keeps a history of what it sent (`base.bus.History`: zenoh-ext's advanced
publisher, a sample cache, heartbeats). The recorder subscribes with zenoh-ext's advanced
subscriber: it detects a publisher's missed samples (by their sequence numbers and the
publisher's heartbeats) and asks that publisher's cache for them, so a recorder frozen for a
while, or started late, receives what was sent meanwhile, late. A sample that comes more than
`LATE` after it was sent is written at the time it was sent (Zenoh's timestamp of it), so the
file stays in the order of the mission.

What no cache still held (a freeze longer than the history) is a *gap*: the advanced
subscriber says how many samples of which publisher are gone for good, and the recorder writes
each gap on `/record/gaps` (`Gaps`: whose key, from the last sample received before it to the
first after, how many), which `record info` lists.

A recorder that starts (late, or again after a death: a new part) asks every publisher's
cache for what it holds (`Seen.ask`): each sample is written once, whether it came live, from
a cache, or both, and what the parts before it already hold (`Tail`) is not written again.
"""

from __future__ import annotations

import bisect
import hashlib
import itertools
import json
import threading
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import zenoh
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader

from seeingeye.broken import BROKEN

LATE = 1_000_000_000  # ns: a sample this late was recovered from its publisher's history
MARGIN = 2_000_000_000  # ns: beyond the history's seconds, for a sample's way to the recorder
GAPS = "/record/gaps"
GAP_SCHEMA = {
    "type": "object",
    "title": "record_gap",
    "description": "samples of one publisher that the recorder missed and no history held",
    "properties": {
        "key": {"type": "string", "description": "the key the publisher puts on"},
        "source": {"type": "string", "description": "the publisher: Zenoh id and entity"},
        "missed": {"type": "integer", "description": "samples lost"},
        "from_ns": {"type": "integer", "description": "the last sample received before it"},
        "to_ns": {"type": "integer", "description": "the first sample received after it"},
    },
    "required": ["key", "source", "missed", "from_ns", "to_ns"],
    "additionalProperties": False,
}


def sent_ns(sample: object) -> int | None:
    """When a sample was sent, by its publisher's clock (Zenoh's timestamp), if stamped."""
    stamp = getattr(sample, "timestamp", None)
    if stamp is None:
        return None
    return int(stamp.get_time().timestamp() * 1e9)


def source_of(sample: object) -> tuple[str, int]:
    """Who sent a sample (its publisher, as Zenoh names it) and its sequence number there."""
    info = getattr(sample, "source_info", None)
    if info is None or info.source_id is None:
        return "", -1
    return str(info.source_id), int(info.source_sn)


class Written:
    """Each publisher's sequence numbers already written, as runs (lo, hi): a sample that
    comes twice (live and from a cache, or from two asks of a cache) is written once."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.runs: dict[str, list[list[int]]] = {}

    def first(self, source: str, sn: int) -> bool:
        """Whether (source, sn) is new, and note it."""
        if not source:
            return True
        with self.lock:
            runs = self.runs.setdefault(source, [])
            if runs and runs[-1][1] + 1 == sn:  # the usual case: the next one
                runs[-1][1] = sn
                return True
            i = bisect.bisect_right(runs, [sn, float("inf")]) - 1
            if i >= 0 and runs[i][0] <= sn <= runs[i][1]:
                return False
            if i >= 0 and runs[i][1] + 1 == sn:
                runs[i][1] = sn
            else:
                runs.insert(i + 1, [sn, sn])
                i += 1
            if i + 1 < len(runs) and runs[i][1] + 1 == runs[i + 1][0]:  # two runs meet
                runs[i][1] = runs.pop(i + 1)[1]
            return True

    def holes(self, source: str) -> int:
        """The sequence numbers missing between the first and the last written of `source`."""
        with self.lock:
            runs = self.runs.get(source, [])
            return sum(b[0] - a[1] - 1 for a, b in itertools.pairwise(runs))

    def sources(self) -> list[str]:
        with self.lock:
            return list(self.runs)


def ask(
    session: zenoh.Session, key: str, receive: Callable[[zenoh.Sample], None], timeout: float = 5.0
) -> int:
    """Every cache of the publishers under `key` (zenoh-ext's `<publisher's key>/@adv/**`
    queryables), its replies handed to `receive` like live samples; how many came."""
    base = key.removesuffix("/**")
    selector = f"{base}/**/@adv/**" if key.endswith("/**") else f"{base}/@adv/**"
    came = 0
    try:
        for reply in session.get(
            selector,
            timeout=timeout,
            consolidation=zenoh.ConsolidationMode.NONE,
            accept_replies=zenoh.ReplyKeyExpr.ANY,
        ):
            if reply.ok is not None:
                came += 1
                receive(reply.ok)
    except zenoh.ZError:
        pass  # the session is closing
    return came


@dataclass(frozen=True)
class Gap:
    key: str
    source: str
    missed: int
    from_ns: int
    to_ns: int

    def json(self) -> bytes:
        return json.dumps(self.__dict__).encode()


SILENCE = 500_000_000  # ns between two samples of a publisher that make a silence


class Gaps:
    """Which publisher puts on which key, when each was last heard and its latest silence
    (from its last sample before to its first after); the gaps found, each placed in its
    publisher's latest silence (a frozen recorder's, for instance)."""

    def __init__(self) -> None:
        self.keys: dict[str, str] = {}  # source → key
        self.heard: dict[str, int] = {}  # source → ns of its last sample
        self.silent: dict[str, tuple[int, int]] = {}  # source → its latest silence
        self.found: list[Gap] = []
        self.reported: Counter[str] = Counter()  # source → samples said lost

    def heard_from(self, source: str, key: str, ns: int) -> None:
        if source:
            self.keys[source] = key
            last = self.heard.get(source)
            if last is not None and ns - last > SILENCE:
                self.silent[source] = (last, ns)
            self.heard[source] = ns

    def missed(self, source: str, count: int, now: int) -> Gap:
        start, end = self.silent.get(source, (self.heard.get(source, now), now))
        gap = Gap(self.keys.get(source, "?"), source, count, start, end)
        self.found.append(gap)
        self.reported[source] += count
        return gap

    @property
    def lost(self) -> int:
        return sum(g.missed for g in self.found)


def _digest(payload: bytes) -> bytes:
    return hashlib.blake2b(payload, digest_size=16).digest()


class Tail:
    """The end of the parts before a new one: when the last of them ends (`end`, log time),
    and what they hold of the last `seconds` (the publishers' history, which their caches
    send the new part again), key by key."""

    def __init__(self, parts: list[Path], seconds: float) -> None:
        overlap = int(seconds * 1e9) + MARGIN
        self.end = 0
        self.held: Counter[tuple[str, bytes]] = Counter()
        window: deque[tuple[int, str, bytes]] = deque()
        for part in parts:
            for ns, key, payload in _raw(part):
                self.end = max(self.end, ns)
                window.append((ns, key, _digest(payload)))
                while window[0][0] < self.end - 2 * overlap:  # recovered ones came late
                    window.popleft()
        for ns, key, digest in window:
            if ns >= self.end - overlap:
                self.held[(key, digest)] += 1
        self.skipped = 0

    def again(self, key: str, payload: bytes, sent: int | None) -> bool:
        """Whether this sample is one the part before already holds (sent before it ended)."""
        if not self.held or (sent is not None and sent > self.end):
            return False
        entry = (key, _digest(payload))
        if self.held[entry] <= 0:
            return False
        self.held[entry] -= 1
        self.skipped += 1
        return True


def _raw(part: Path):
    """(log time, key, payload) of a part's raw channels, read linearly (it may be cut)."""
    keys: dict[int, str] = {}
    try:
        with part.open("rb") as f:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Channel) and record.topic.startswith("raw/"):
                    keys[record.id] = record.metadata.get("zenoh_key", record.topic[4:])
                elif isinstance(record, Message) and record.channel_id in keys:
                    yield record.log_time, keys[record.channel_id], record.data
    except BROKEN:
        return  # a cut part: what came before the cut
