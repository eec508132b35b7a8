"""Just enough of a Foxglove WebSocket client for the tests: the handshake, the server's JSON
ops (serverInfo, advertise), a subscription and its binary messageData frames."""

from __future__ import annotations

import base64
import json
import os
import socket
import struct
import time


class FoxgloveClient:
    def __init__(self, port: int, timeout: float = 10.0) -> None:
        deadline = time.monotonic() + timeout
        while True:  # the server may still be starting
            try:
                self.sock = socket.create_connection(("127.0.0.1", port), timeout=timeout)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall(
            (
                f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
            ).encode()
        )
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(1)
            if not chunk:
                raise ConnectionError(f"no handshake: {head!r}")
            head += chunk
        self.handshake = head.decode(errors="replace")
        self.channels: dict[int, dict] = {}  # advertised, by id

    def close(self) -> None:
        self.sock.close()

    def _exact(self, n: int) -> bytes:
        data = b""
        while len(data) < n:
            chunk = self.sock.recv(n - len(data))
            if not chunk:
                raise ConnectionError("the server closed the connection")
            data += chunk
        return data

    def frame(self) -> tuple[int, bytes]:
        """The next whole message: (opcode, payload); pings and pongs skipped."""
        payload, opcode = b"", None
        while True:
            first, second = self._exact(2)
            size = second & 0x7F
            if size == 126:
                size = struct.unpack(">H", self._exact(2))[0]
            elif size == 127:
                size = struct.unpack(">Q", self._exact(8))[0]
            mask = self._exact(4) if second & 0x80 else b""
            body = self._exact(size)
            if mask:
                body = bytes(b ^ mask[i % 4] for i, b in enumerate(body))
            code = first & 0x0F
            if code in (0x9, 0xA):
                continue
            opcode = code if opcode is None else opcode
            payload += body
            if first & 0x80:
                return opcode, payload

    def send(self, op: dict) -> None:
        body = json.dumps(op).encode()
        mask = os.urandom(4)
        head = bytes([0x81])
        if len(body) < 126:
            head += bytes([0x80 | len(body)])
        else:
            head += bytes([0x80 | 126]) + struct.pack(">H", len(body))
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(body)))

    def until_advertised(self, topics: set[str], timeout: float) -> None:
        """Read the server's ops until every one of `topics` is advertised."""
        deadline = time.monotonic() + timeout
        while not topics <= (seen := {c["topic"] for c in self.channels.values()}):
            if time.monotonic() > deadline:
                raise TimeoutError(f"advertised only {sorted(seen)}")
            opcode, payload = self.frame()
            if opcode == 0x1:
                op = json.loads(payload)
                if op.get("op") == "advertise":
                    self.channels.update({c["id"]: c for c in op["channels"]})

    def subscribe(self, topic: str, sid: int = 1) -> None:
        channel = next(i for i, c in self.channels.items() if c["topic"] == topic)
        self.send({"op": "subscribe", "subscriptions": [{"id": sid, "channelId": channel}]})

    def messages(self, sid: int, count: int, timeout: float) -> list[tuple[int, bytes]]:
        """(log time ns, payload) of the next `count` messages of subscription `sid`."""
        got: list[tuple[int, bytes]] = []
        deadline = time.monotonic() + timeout
        while len(got) < count and time.monotonic() < deadline:
            opcode, payload = self.frame()
            if opcode == 0x2 and payload[0] == 0x01:
                which, stamp = struct.unpack_from("<IQ", payload, 1)
                if which == sid:
                    got.append((stamp, payload[13:]))
        return got
