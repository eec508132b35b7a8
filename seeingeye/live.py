"""A live Foxglove view: the app's "Open connection" (Foxglove WebSocket, ws://HOST:PORT) shows
the JSON channels as they are written — the recorder's during a mission (`launch --live`), the
recording's on a replay (`record play --live`). The same topics and schemas as the MCAP file, so
the shipped layout (`record layout`) works on both."""

from __future__ import annotations

from typing import Any

DEFAULT_PORT = 8765


class LiveError(Exception):
    """The server could not start (a port already taken, mostly)."""


class Live:
    def __init__(self, port: int = DEFAULT_PORT, host: str = "127.0.0.1") -> None:
        import foxglove

        self._foxglove = foxglove
        try:
            self.server = foxglove.start_server(name="seeingeye", host=host, port=port)
        except Exception as err:  # the SDK raises its own error types from Rust
            raise LiveError(f"cannot serve Foxglove on {host}:{port} ({err})") from err
        self.url = f"ws://{host}:{self.server.port}"
        self.channels: dict[str, Any] = {}

    def log(self, topic: str, schema: str | None, body: bytes | None, data: bytes, ns: int) -> None:
        """One JSON message on `topic`, with its JSON Schema (`schema` its name, `body` its
        text), stamped `ns` nanoseconds since the epoch."""
        channel = self.channels.get(topic)
        if channel is None:
            fox = self._foxglove
            described = (
                fox.Schema(name=schema, encoding="jsonschema", data=body)
                if schema is not None and body
                else None
            )
            channel = self.channels[topic] = fox.Channel(
                topic, schema=described, message_encoding="json"
            )
        channel.log(data, log_time=ns)

    def stop(self) -> None:
        self.server.stop()
