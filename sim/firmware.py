"""The e-puck's firmware, as the serial link sees it: the SerCom protocol, no I/O.

`VirtualEpuck.feed(bytes)` takes what a client wrote and returns what the robot answers,
following shared/notes/epuck-protocol.md: the banner, ASCII commands ended by `\\r` or `\\n`
(leading line ends skipped, lowercase accepted), the exact replies, `z,Command not found`,
wheel speeds clamped to ±1000 steps/s, 16-bit step counters that wrap, the LEDs, `S` and `R`,
and the binary mode (`-letter` bytes, little-endian int16 arguments, replies sent in one block
at the 0x00 terminator). Like the real firmware it has no watchdog: it keeps its last speeds
until told otherwise. `advance(dt)` turns the motors for `dt` seconds and returns the whole
steps each wheel made, which the world's physics turns into motion.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

from base.epuck import MAX_WHEEL, RING_LEDS

BANNER = (
    b"\f\aWELCOME to the SerCom protocol on e-Puck\r\n"
    b'the EPFL education robot type "H" for help\r\n'
)
VERSION = b"v,Version 1.1.2 (seeing-eye virtual e-puck)\r\n"
NOT_FOUND = b"z,Command not found\r\n"
HELP = (
    b'"B"  Body led 0=off 1=on 2=inverse\r\n'
    b'"D"  Set motor speed left,right\r\n'
    b'"E"  Get motor speed left,right\r\n'
    b'"F"  Front led 0=off 1=on 2=inverse\r\n'
    b'"L"  Led number,0=off 1=on 2=inverse\r\n'
    b'"N"  Proximity\r\n'
    b'"O"  Light sensors\r\n'
    b'"P"  Set motor position left,right\r\n'
    b'"Q"  Get motor position left,right\r\n'
    b'"R"  Reset e-puck\r\n'
    b'"S"  Stop e-puck and turn off leds\r\n'
    b'"V"  Version of SerCom\r\n'
)
MAX_LINE = 64  # the firmware's command buffer; longer lines are cut
# binary commands: argument bytes each takes
_BINARY_ARGS = {"D": 4, "P": 4, "L": 2, "B": 1, "F": 1, "E": 0, "Q": 0, "N": 0, "O": 0, "S": 0}


def wrap16(value: int) -> int:
    """A counter as the robot's signed 16-bit integer holds it."""
    return (value + 0x8000) % 0x10000 - 0x8000


def clamp_speed(value: int) -> int:
    return max(-MAX_WHEEL, min(MAX_WHEEL, value))


@dataclass
class VirtualEpuck:
    """One robot's firmware state; not thread-safe (its owner serialises calls)."""

    left: int = 0  # wheel speeds, steps/s
    right: int = 0
    counts: list[int] = field(default_factory=lambda: [0, 0])  # step counters, unwrapped
    ring: list[bool] = field(default_factory=lambda: [False] * RING_LEDS)
    body: bool = False
    front: bool = False
    commands: int = 0  # commands carried out, for the world's figures
    unknown: int = 0  # commands answered with z
    resets: int = 0
    _buffer: bytearray = field(default_factory=bytearray)
    _binary: bytearray | None = None  # the reply block while in binary mode
    _block: bytes = b""  # the last finished reply block
    _residue: list[float] = field(default_factory=lambda: [0.0, 0.0])  # fractional steps

    def boot(self) -> bytes:
        return BANNER

    # --- the motors -------------------------------------------------------------------
    def advance(self, dt: float) -> tuple[int, int]:
        """Turn the wheels for `dt` seconds; the whole steps each made (stepper motors)."""
        made = []
        for i, speed in enumerate((self.left, self.right)):
            exact = self._residue[i] + speed * dt
            whole = int(exact)  # toward zero: a step is made or not
            self._residue[i] = exact - whole
            self.counts[i] += whole
            made.append(whole)
        return made[0], made[1]

    @property
    def leds(self) -> int:
        """The ring LEDs as a bit mask (bit n: LED n), body LED bit 8, front LED bit 9."""
        mask = sum(1 << n for n, on in enumerate(self.ring) if on)
        return mask | (self.body << 8) | (self.front << 9)

    # --- the link ---------------------------------------------------------------------
    def feed(self, data: bytes) -> bytes:
        """Take the bytes a client sent; return the robot's answer to every complete command."""
        self._buffer += data
        out = bytearray()
        while self._buffer:
            if self._binary is not None:
                if not self._binary_step():
                    break
                if self._binary is None:  # the block ended: send it
                    out += self._block
                continue
            first = self._buffer[0]
            if first in b"\r\n\x00":  # a NUL between commands is skipped, as Asercom does
                del self._buffer[0]
            elif first >= 0x80:
                self._binary = bytearray()
            else:
                ends = (self._buffer.find(b"\r"), self._buffer.find(b"\n"))
                end = min((i for i in ends if i >= 0), default=-1)
                if end < 0:
                    if len(self._buffer) > MAX_LINE:  # no line end in sight: the buffer is cut
                        end = MAX_LINE
                    else:
                        break
                line = bytes(self._buffer[:end])[:MAX_LINE]
                del self._buffer[: end + 1]
                out += self._ascii(line.decode("latin-1"))
        return bytes(out)

    def _ascii(self, line: str) -> bytes:
        self.commands += 1
        letter = line[:1].upper()
        args = _ints(line[2:]) if line[1:2] == "," else []
        if letter == "D":
            self.left = clamp_speed(args[0]) if len(args) > 0 else self.left
            self.right = clamp_speed(args[1]) if len(args) > 1 else self.right
            return b"d\r\n"
        if letter == "E":
            return b"e,%d,%d\r\n" % (self.left, self.right)
        if letter == "Q":
            return b"q,%d,%d\r\n" % (wrap16(self.counts[0]), wrap16(self.counts[1]))
        if letter == "P":
            if len(args) > 0:
                self.counts[0] = args[0]
            if len(args) > 1:
                self.counts[1] = args[1]
            return b"p\r\n"
        if letter == "N":
            return b"n," + b",".join(b"0" for _ in range(8)) + b"\r\n"
        if letter == "O":
            return b"o," + b",".join(b"0" for _ in range(8)) + b"\r\n"
        if letter == "L":
            if len(args) >= 2:
                self._ring_led(args[0], args[1])
            return b"l\r\n"
        if letter in ("B", "F"):
            if args:
                name = "body" if letter == "B" else "front"
                setattr(self, name, _switch(getattr(self, name), args[0]))
            return letter.lower().encode() + b"\r\n"
        if letter == "S":
            self._stop()
            return b"s\r\n"
        if letter == "R":
            self._reset()
            return b"r\r\n" + BANNER
        if letter == "V":
            return VERSION
        if letter == "H":
            return HELP
        self.unknown += 1
        return NOT_FOUND

    def _binary_step(self) -> bool:
        """Carry out one binary command; False when its bytes are not all in yet."""
        assert self._binary is not None
        code = self._buffer[0]
        if code == 0:  # the terminator: the reply block goes out
            del self._buffer[0]
            self._block = bytes(self._binary)
            self._binary = None
            return True
        if code < 0x80:  # not a binary command: the firmware skips it
            del self._buffer[0]
            return True
        letter = chr(0x100 - code)
        need = _BINARY_ARGS.get(letter, 0)
        if len(self._buffer) < 1 + need:
            return False
        args = bytes(self._buffer[1 : 1 + need])
        del self._buffer[: 1 + need]
        self.commands += 1
        reply = self._binary
        if letter == "D":
            left, right = struct.unpack("<hh", args)
            self.left, self.right = clamp_speed(left), clamp_speed(right)
        elif letter == "P":
            self.counts[0], self.counts[1] = struct.unpack("<hh", args)
        elif letter == "L":
            self._ring_led(args[0], args[1])
        elif letter in ("B", "F"):
            name = "body" if letter == "B" else "front"
            setattr(self, name, _switch(getattr(self, name), args[0]))
        elif letter == "E":
            reply += struct.pack("<hh", self.left, self.right)
        elif letter == "Q":
            reply += struct.pack("<hh", wrap16(self.counts[0]), wrap16(self.counts[1]))
        elif letter in ("N", "O"):
            reply += bytes(16)
        elif letter == "S":
            self._stop()
        else:
            self.unknown += 1
        return True

    def _ring_led(self, n: int, state: int) -> None:
        for i in range(RING_LEDS) if n >= RING_LEDS else [n] if n >= 0 else []:
            self.ring[i] = _switch(self.ring[i], state)

    def _stop(self) -> None:
        self.left = self.right = 0
        self.ring = [False] * RING_LEDS
        self.body = self.front = False

    def _reset(self) -> None:
        self._stop()
        self.counts = [0, 0]
        self._residue = [0.0, 0.0]
        self.resets += 1


def _switch(on: bool, state: int) -> bool:
    return {0: False, 1: True, 2: not on}.get(state, on)


def _ints(text: str) -> list[int]:
    """The leading comma-separated integers, as the firmware's sscanf reads them."""
    values = []
    for part in text.split(","):
        part = part.strip()
        sign = -1 if part.startswith("-") else 1
        digits = part.lstrip("+-")
        number = ""
        for ch in digits:
            if ch not in "0123456789":  # not isdigit(): '²' is a digit to Python
                break
            number += ch
        if not number:
            break
        values.append(sign * int(number))
        if len(number) != len(digits):
            break
    return values
