"""A live Foxglove view: the app's "Open connection" (Foxglove WebSocket, ws://HOST:PORT) shows
the channels as they are written — the recorder's during a mission (`launch --live`), the
recording's on a replay (`record play --live`): the same topics, encodings and schemas as the
MCAP file (protobuf views, JSON messages), so the shipped layout (`record layout`) works on
both. Raw msgpack channels stay off it: the app does not decode msgpack.

Declare every channel you know of up front (`channels=`): foxglove-sdk (0.30) advertises a
channel made while a client is connected before it can take that client's subscription, so a
quick client (the app) can be told "Unknown channel ID" and never see that topic. Channels that
exist when a client connects are advertised to it before it is heard."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

DEFAULT_PORT = 8765
Described = tuple[str, str, bytes]  # a schema: name, encoding, text
Declared = tuple[str, str, Described | None]  # a channel: topic, message encoding, schema


class LiveError(Exception):
    """The server could not start (a port already taken, mostly)."""


class Live:
    def __init__(
        self, port: int = DEFAULT_PORT, host: str = "127.0.0.1", channels: Iterable[Declared] = ()
    ) -> None:
        import foxglove

        self._foxglove = foxglove
        self.context = foxglove.Context()  # its own channels, not the process's global ones
        self.channels: dict[str, Any] = {}
        for topic, encoding, schema in channels:  # before any client can connect
            self._declare(topic, encoding, schema)
        try:
            self.server = foxglove.start_server(
                name="seeingeye", host=host, port=port, context=self.context
            )
        except Exception as err:  # the SDK raises its own error types from Rust
            raise LiveError(f"cannot serve Foxglove on {host}:{port} ({err})") from err
        self.url = f"ws://{host}:{self.server.port}"

    def _declare(self, topic: str, encoding: str, schema: Described | None) -> Any:
        fox = self._foxglove
        described = (
            fox.Schema(name=schema[0], encoding=schema[1], data=schema[2])
            if schema is not None
            else None
        )
        channel = self.channels[topic] = fox.Channel(
            topic, schema=described, message_encoding=encoding, context=self.context
        )
        return channel

    def log(
        self, topic: str, encoding: str, schema: Described | None, data: bytes, ns: int
    ) -> None:
        """One message on `topic` in `encoding` ("json" or "protobuf"), with its schema
        (name, schema encoding, text), stamped `ns` nanoseconds since the epoch. A topic not
        declared gets its channel now (see the module's note on why that is a risk)."""
        channel = self.channels.get(topic) or self._declare(topic, encoding, schema)
        channel.log(data, log_time=ns)

    def stop(self) -> None:
        self.server.stop()
