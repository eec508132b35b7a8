"""A Bluetooth serial link as it really is, between an agent and its virtual e-puck: latency
and jitter, bytes lost or corrupted, and outages during which nothing gets through while the
robot drives on at its last wheel speeds. Pure: it is told the time and given the bytes.

Every figure is in world seconds, as a robot in the lab lives them (`speed` turns them into
wall seconds). The defaults (`LinkFaults()`, a `[link]` table with no keys) stand for a loaded
piconet of seven e-pucks, our estimate, not a measurement: Bluetooth's master polls its slaves
in turn, a 1.25 ms slot pair each, so seven take ~9 ms a round, and RFCOMM adds its own
buffering; the e-puck's tools wait "tens of milliseconds" for a reply and time out after about
half a second (shared/notes/epuck-protocol.md), and the paper's high-level calls cost "tenths
of a second" (SPEC §6). Hence 20 ms ± 15 ms one way. Baseband retransmission makes RFCOMM
nearly lossless; what is lost or garbled is mostly at the robot's UART at 115200 baud: 1 byte
in 10⁴ each way. Outages (the piconet's master busy, a robot near the edge of range): 1.5 s,
on average once every 120 s per robot.
"""

from __future__ import annotations

import random
from dataclasses import dataclass


@dataclass(frozen=True)
class LinkFaults:
    """A link's faults, world seconds and per-byte probabilities."""

    latency: float = 0.020  # one way
    jitter: float = 0.015  # ± uniformly
    loss: float = 1e-4  # each byte, each way
    corruption: float = 1e-4  # each byte, each way: one bit flipped
    outage: float = 1.5  # how long an outage lasts
    outage_every: float = 120.0  # mean seconds between outages (0: none)


PERFECT = LinkFaults(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class Radio:
    """One link's two directions: bytes go in with `send` and come out with `due` once their
    time has come; `cut` scripts an outage. Times are wall seconds; `speed` world seconds a
    wall second."""

    def __init__(self, faults: LinkFaults, speed: float, seed: int) -> None:
        self.faults = faults
        self.speed = speed
        self.random = random.Random(seed)
        self.queues: dict[str, list[tuple[float, bytes]]] = {"up": [], "down": []}
        self.outages: list[tuple[float, float]] = []  # (start, end), wall seconds
        self.next_outage: float | None = None
        self.lost = self.garbled = self.blocked = 0  # bytes

    def _wall(self, world: float) -> float:
        return world / self.speed

    def cut(self, start: float, seconds: float) -> None:
        """An outage of `seconds` (world) from wall time `start`."""
        self.outages.append((start, start + self._wall(seconds)))

    def down(self, now: float) -> bool:
        """Whether the link is out at wall time `now` (drawing the random outages as time goes)."""
        f = self.faults
        if f.outage_every > 0 and f.outage > 0:
            if self.next_outage is None:
                self.next_outage = now + self._wall(self.random.expovariate(1 / f.outage_every))
            while self.next_outage <= now:
                self.outages.append((self.next_outage, self.next_outage + self._wall(f.outage)))
                self.next_outage += self._wall(
                    f.outage + self.random.expovariate(1 / f.outage_every)
                )
        self.outages = [o for o in self.outages if o[1] > now]
        return any(start <= now < end for start, end in self.outages)

    def send(self, way: str, data: bytes, now: float) -> None:
        """`data` into the link at wall time `now`, `way` "up" (agent → robot) or "down"."""
        if not data:
            return
        if self.down(now):
            self.blocked += len(data)
            return
        f = self.faults
        out = bytearray()
        for byte in data:
            if f.loss and self.random.random() < f.loss:
                self.lost += 1
                continue
            if f.corruption and self.random.random() < f.corruption:
                byte ^= 1 << self.random.randrange(8)
                self.garbled += 1
            out.append(byte)
        delay = f.latency + (self.random.uniform(-f.jitter, f.jitter) if f.jitter else 0.0)
        queue = self.queues[way]
        when = now + self._wall(max(0.0, delay))
        if queue:  # a serial link keeps its bytes in order
            when = max(when, queue[-1][0])
        queue.append((when, bytes(out)))

    def due(self, way: str, now: float) -> bytes:
        """What has come out of the link's `way` by wall time `now`."""
        queue = self.queues[way]
        out = bytearray()
        while queue and queue[0][0] <= now:
            out += queue.pop(0)[1]
        return bytes(out)

    def next_due(self) -> float | None:
        """The wall time of the next bytes to come out, either way."""
        times = [q[0][0] for q in self.queues.values() if q]
        return min(times) if times else None
