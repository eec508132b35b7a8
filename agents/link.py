"""The agent's serial link to its e-puck (SPEC §6; shared/notes/epuck-protocol.md).

The same code opens `/dev/rfcomm0` on a real robot and the world's pseudo-terminal in the
simulation. Each command is written as an ASCII line and its reply awaited with a timeout;
a reply that does not start with the command's letter is garbage and skipped (the input is
flushed before each command, so the link resynchronises by itself); a command that times out
is sent again, up to `retries` times. A port that fails or vanishes is closed and reopened
with a growing back-off; while it is down, commands raise `LinkError` at once instead of
blocking the control loop. Counters of every kind of trouble are kept for the figures.
"""

from __future__ import annotations

import contextlib
import termios
import time
from collections import Counter

import serial

from base.epuck import BAUD, MAX_WHEEL
from base.logs import logger

log = logger("link")
# what a failing port raises: pyserial's own, the OS's, and termios' (not an OSError)
PORT_ERRORS = (serial.SerialException, OSError, termios.error)
START_GRACE = 3.0  # seconds: how long a port may be missing at start-up before it is said


class LinkError(Exception):
    """The robot could not be reached or did not answer."""


class EpuckLink:
    def __init__(
        self,
        port: str,
        *,
        timeout: float = 0.5,
        retries: int = 3,
        backoff: tuple[float, float] = (0.05, 1.0),
    ) -> None:
        self.port = port
        self.timeout = timeout
        self.retries = retries
        self.backoff = backoff
        self.trouble: Counter[str] = Counter()
        self._serial: serial.Serial | None = None
        self._wait = backoff[0]
        self._next_try = 0.0
        self._quiet_until = 0.0  # at start-up the world may not have made its port yet
        self._warned = False  # this outage was said
        self.last_error = ""

    # --- the port ---------------------------------------------------------------------
    def connect(self, deadline: float) -> bool:
        """Try to open the port until `deadline` (monotonic seconds); True once open. A port
        that is not there yet is said only after START_GRACE seconds (a simulated robot's
        pseudo-terminal appears when the world has started)."""
        self._quiet_until = time.monotonic() + START_GRACE
        while not self._open():
            if time.monotonic() + self._wait > deadline:
                return False
            time.sleep(max(0.0, self._next_try - time.monotonic()))
        return True

    def _open(self) -> bool:
        if self._serial is not None:
            return True
        now = time.monotonic()
        if now < self._next_try:
            return False
        try:
            self._serial = serial.Serial(
                self.port, BAUD, timeout=self.timeout, write_timeout=self.timeout
            )
        except (*PORT_ERRORS, ValueError) as err:
            self.trouble["open failed"] += 1
            self.last_error = str(err)
            self._next_try = now + self._wait
            self._wait = min(self._wait * 2, self.backoff[1])
            if not self._warned and now >= self._quiet_until:
                self._warned = True
                log.warning("cannot open %s (%s); retrying", self.port, err)
            return False
        self._wait = self.backoff[0]
        self._warned = False
        self.trouble["opened"] += 1
        return True

    def _drop(self, err: Exception) -> None:
        self.trouble["port lost"] += 1
        log.warning("link to %s lost (%s); reconnecting", self.port, err)
        self.close()
        self._next_try = time.monotonic() + self._wait

    def close(self) -> None:
        if self._serial is not None:
            with contextlib.suppress(*PORT_ERRORS):
                self._serial.close()
            self._serial = None

    def __enter__(self) -> EpuckLink:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    # --- commands ---------------------------------------------------------------------
    def command(self, line: str, tries: int | None = None) -> str:
        """Send one ASCII command; its reply line (without the line end), or LinkError after
        `tries` tries (the link's `retries`)."""
        letter = line[:1].lower()
        tries = tries or self.retries
        for _ in range(tries):
            if not self._open():
                raise LinkError(f"{self.port} is not open")
            assert self._serial is not None
            try:
                self._serial.reset_input_buffer()  # stale answers and garbage go
                self._serial.write(line.encode("ascii") + b"\r")
                deadline = time.monotonic() + self.timeout
                while time.monotonic() < deadline:
                    raw = self._serial.read_until(b"\n")
                    if not raw.endswith(b"\n"):
                        break  # timed out inside the line
                    reply = raw.strip(b"\r\n\f\a").decode("latin-1")
                    if reply[:1] == letter:
                        return reply
                    self.trouble["garbage"] += 1
                self.trouble["timeout"] += 1
                # a stray byte ≥ 0x80 leaves the robot in binary mode, swallowing ASCII lines
                # until a 0x00: end any such block before trying again
                self._serial.write(b"\x00\r")
            except PORT_ERRORS as err:
                self._drop(err)
        raise LinkError(f"no answer to {line!r} from {self.port} after {tries} tries")

    def speed(self, left: int, right: int, tries: int | None = None) -> None:
        left = max(-MAX_WHEEL, min(MAX_WHEEL, int(left)))
        right = max(-MAX_WHEEL, min(MAX_WHEEL, int(right)))
        self.command(f"D,{left},{right}", tries)

    def stop(self) -> None:
        """Wheels to zero (LEDs stay: the camera may be watching them)."""
        self.command("D,0,0")

    def halt(self, within: float) -> bool:
        """Stop the robot, reconnecting if need be, for up to `within` seconds: no watchdog on
        the robot, so a stop that gives up is a robot left driving. True once it answered."""
        deadline = time.monotonic() + within
        while True:
            try:
                self.stop()
                return True
            except LinkError:
                if time.monotonic() >= deadline:
                    return False
                self.connect(deadline)

    def speeds(self) -> tuple[int, int]:
        return _pair(self.command("E"))

    def counters(self) -> tuple[int, int]:
        return _pair(self.command("Q"))

    def led(self, n: int, state: int) -> None:
        """Ring LED n (0–7, 8 and over: all) to state 0 off, 1 on, 2 toggle."""
        self.command(f"L,{n},{state}")

    def body_led(self, state: int) -> None:
        self.command(f"B,{state}")

    def front_led(self, state: int) -> None:
        self.command(f"F,{state}")

    def version(self) -> str:
        return self.command("V")


def _pair(reply: str) -> tuple[int, int]:
    parts = reply.split(",")
    try:
        return int(parts[1]), int(parts[2])
    except (IndexError, ValueError):
        raise LinkError(f"malformed reply {reply!r}") from None
