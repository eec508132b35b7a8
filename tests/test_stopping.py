"""A stop signal lands only where it cannot cut a library's lock handling short."""

from __future__ import annotations

import logging
import signal
import subprocess
import sys
import threading
import time

from conftest import ROOT

from base.stopping import landing


def test_in_the_projects_own_code_a_stop_lands_at_once():
    here = sys._getframe()
    assert landing(here) is here


def test_inside_a_condition_wait_it_lands_in_the_frame_that_called_it():
    """The predicate is project code too, but it runs with threading's lock handling around
    it: the stop waits for the call to return to this frame."""
    here = sys._getframe()
    seen = []
    changed = threading.Condition()
    with changed:
        changed.wait_for(lambda: seen.append(landing(sys._getframe())) or True, timeout=1.0)
    assert seen == [here]


def test_inside_a_log_handler_it_lands_where_the_log_call_was_made():
    here = sys._getframe()
    seen = []

    class Spy(logging.Handler):  # emit runs under the handler's lock
        def emit(self, record: logging.LogRecord) -> None:
            seen.append(landing(sys._getframe()))

    log = logging.getLogger("test_stopping")
    spy = Spy()
    log.addHandler(spy)
    try:
        log.warning("a line")
    finally:
        log.removeHandler(spy)
    assert seen == [here]


CHILD = """
import sys, threading, time
from base.stopping import leave_on
got = threading.Event()
def setter():
    while True:
        got.set()
        time.sleep(0.0001)
threading.Thread(target=setter, daemon=True).start()
leave_on(lambda: SystemExit(3))
print("ready", flush=True)
try:
    while True:  # nearly all the time inside threading's code, with a lock taken and given
        got.wait(0.5)
        got.clear()
finally:
    print("lock free" if got._cond.acquire(timeout=1.0) else "lock lost", flush=True)
    time.sleep(0.3)  # a clean-up the second signal must not cut short
    print("cleaned up", flush=True)
"""


def test_a_process_stopped_while_waiting_leaves_by_its_clean_up_with_its_locks_whole():
    for _ in range(5):
        child = subprocess.Popen(
            [sys.executable, "-c", CHILD], cwd=ROOT, stdout=subprocess.PIPE, text=True
        )
        try:
            assert child.stdout is not None and child.stdout.readline() == "ready\n"
            time.sleep(0.05)
            child.send_signal(signal.SIGTERM)
            time.sleep(0.05)
            child.send_signal(signal.SIGTERM)
            out = child.communicate(timeout=10)[0]
        finally:
            child.kill()
        assert child.returncode == 3, out
        assert out == "lock free\ncleaned up\n"
