"""Virtual e-pucks behind pseudo-terminals: the world's end of each robot's serial link.

`EpuckPort` opens a pseudo-terminal, puts it in raw mode (no echo, no line editing), links a
stable path to it (`<run>/obs1.tty` → `/dev/pts/N`, the simulation's `/dev/rfcomm0`) and
feeds what the agent writes to a `VirtualEpuck`, noting when a client last wrote (`heard`).
The world keeps its own handle on the terminal's slave side, so an agent that closes the port
or dies does not turn the master into an error, and a restarted agent finds the same robot,
still driving. Writes never block
the world: an answer nobody reads is dropped and counted.
"""

from __future__ import annotations

import contextlib
import os
import time
import tty
from pathlib import Path

from base.logs import logger
from sim.firmware import VirtualEpuck
from sim.radio import Radio

log = logger("world")


class EpuckPort:
    def __init__(
        self,
        link: Path | None = None,
        epuck: VirtualEpuck | None = None,
        radio: Radio | None = None,
    ) -> None:
        self.epuck = epuck or VirtualEpuck()
        self.radio = radio  # the link's faults (`sim.radio`); None: a perfect wire
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self.master, False)
        self.device = os.ttyname(self._slave)
        self.link = link
        self.dropped = 0  # answer bytes nobody read
        self.faults = 0  # inputs the firmware failed on
        self.heard = time.monotonic()  # when a client last wrote to the robot
        if link is not None:
            link.unlink(missing_ok=True)
            link.symlink_to(self.device)
        self.write(self.epuck.boot())

    @property
    def path(self) -> str:
        return str(self.link or self.device)

    def fileno(self) -> int:
        return self.master

    def pump(self) -> int:
        """Answer whatever the client has sent (through the radio's faults when it has one);
        the bytes read."""
        try:
            data = os.read(self.master, 4096)
        except (BlockingIOError, OSError):
            return 0
        if self.radio is None:
            self._feed(data)
        else:
            self.radio.send("up", data, time.monotonic())
            self.tick(time.monotonic())
        return len(data)

    def tick(self, now: float) -> None:
        """Whatever the radio holds that is due by `now`: to the robot, and its answers back."""
        if self.radio is None:
            return
        self._feed(self.radio.due("up", now))
        self.write(self.radio.due("down", now))

    def _feed(self, data: bytes) -> None:
        if not data:
            return
        self.heard = time.monotonic()
        try:
            answer = self.epuck.feed(data)
        except Exception as err:  # a firmware bug must not take the whole world down
            self.faults += 1
            if self.faults == 1:
                log.exception("virtual e-puck on %s failed on %r: %s", self.device, data, err)
            return
        if self.radio is None:
            self.write(answer)
        else:
            self.radio.send("down", answer, time.monotonic())

    def write(self, data: bytes) -> None:
        while data:
            try:
                sent = os.write(self.master, data)
            except (BlockingIOError, OSError):
                self.dropped += len(data)
                return
            data = data[sent:]

    def close(self) -> None:
        if self.link is not None:
            self.link.unlink(missing_ok=True)
        for fd in (self.master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
