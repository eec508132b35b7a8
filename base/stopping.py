"""Leaving a process on SIGTERM (or SIGINT) without breaking a lock on the way out.

A signal handler that raises lands on whatever the main thread runs at that moment. Inside the
standard library's own lock handling it leaves a lock held or half released: measured here, a
raise in `threading.Condition.__exit__` kept the lock, one in `Condition._release_save` released
it twice. A Zenoh callback thread that then waits on that lock never returns, and the session's
close waits for it for ever: the launcher hung so once in CI, with every child gone.

So the exception lands only in this project's own code, outside every call into `threading`,
`logging`, `queue` or `subprocess`: at once when the main thread is there, else at the next line
of the project's frame that made the call, once that call has returned (a trace on that one
frame, as a debugger's breakpoint). It is raised once: a second signal does not cut the first
one's clean-up (stopping the robot, closing the session) short.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable
from types import FrameType
from typing import Any

OURS = {"__main__", "agents", "camera_gps", "coordinator", "seeingeye", "sim", "conftest"}
LOCKING = {"threading", "logging", "queue", "subprocess"}


def landing(frame: FrameType | None) -> FrameType | None:
    """Where an exception meant for `frame`'s thread may land: the innermost frame of the
    project's code with no frame of a locking module around it (None: nowhere better than
    `frame` itself)."""
    stack = []
    while frame is not None:
        stack.append(frame)
        frame = frame.f_back
    inside = max((i for i, f in enumerate(stack) if _package(f) in LOCKING), default=-1)
    return next((f for f in stack[inside + 1 :] if _ours(_package(f))), None)


def _package(frame: FrameType) -> str:
    return str(frame.f_globals.get("__name__", "")).split(".")[0]


def _ours(package: str) -> bool:
    return package in OURS or package.startswith("test_")  # the tests are the project's too


Handler = Callable[[int, FrameType | None], None]


def leave_on(
    make: Callable[[], BaseException], signals: tuple[int, ...] = (signal.SIGTERM,)
) -> Handler:
    """Install, for `signals`, a handler that raises `make()` once, where it is safe to.
    Returns the handler."""
    raised: list[bool] = []

    def handler(_signum: int, frame: FrameType | None) -> None:
        if raised:
            return
        raised.append(True)
        target = landing(frame)
        if target is None or target is frame:
            raise make()

        def trace(_frame: FrameType, _event: str, _arg: Any) -> None:
            sys.settrace(None)
            target.f_trace = None
            raise make()

        target.f_trace_lines = True
        target.f_trace = trace
        sys.settrace(_calls)  # tracing on for this thread; only `target` is traced

    for signum in signals:
        signal.signal(signum, handler)
    return handler


def _calls(_frame: FrameType, _event: str, _arg: Any) -> None:
    """The thread's trace function while a stop waits to land: new frames are not traced."""
    return None
