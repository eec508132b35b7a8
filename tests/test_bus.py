"""The bus on loopback: delivery, garbage dropped and counted, namespaces apart, liveliness."""

import subprocess
import sys
import threading
import time
import uuid

import pytest

from base.bus import Bus
from base.messages import Command, Report, encode

WAIT = 10.0  # seconds; every wait ends on an event long before this on a healthy machine


class Inbox:
    """Collects what a subscriber receives; `wait` blocks until a predicate holds."""

    def __init__(self) -> None:
        self.items: list = []
        self.changed = threading.Condition()

    def __call__(self, *item) -> None:
        with self.changed:
            self.items.append(item)
            self.changed.notify_all()

    def wait(self, predicate, timeout: float = WAIT) -> bool:
        with self.changed:
            return self.changed.wait_for(lambda: predicate(self.items), timeout)


@pytest.fixture
def namespace():
    return f"test-{uuid.uuid4().hex[:8]}"


@pytest.fixture
def hub(namespace):
    with Bus(namespace) as bus:
        yield bus


def report(step: int) -> Report:
    return Report("obs1", step, (1, 2), True, [(0, 1, 0)])


def send_until(bus: Bus, inbox: Inbox, make, predicate) -> None:
    """Publish until the subscriber has it: a new session takes a moment to join the mesh."""
    deadline = time.monotonic() + WAIT
    while time.monotonic() < deadline:
        bus.publish("robot/obs1/report", make())
        if inbox.wait(predicate, timeout=0.2):
            return
    raise AssertionError("the message never arrived")


def test_a_message_crosses_between_two_sessions(hub, namespace):
    inbox = Inbox()
    hub.subscribe("robot/*/report", Report, inbox)
    with Bus(namespace, connect=hub.endpoints()) as other:
        send_until(other, inbox, lambda: report(1), lambda items: len(items) >= 1)
    key, message = inbox.items[0]
    assert key == f"{namespace}/robot/obs1/report"
    assert message == report(1)


@pytest.mark.parametrize(
    "stray",
    [Command("obs1", 2, (0, 0)), Report("obs2", 2, (0, 0), True, [])],
    ids=["another kind", "another robot's"],
)
def test_a_message_under_another_key_is_dropped_and_the_subscribers_are_declared_again(
    hub, namespace, stray
):
    """What a subscriber sees when Zenoh resolves a key with the wrong table (measured after a
    cut link came back): the message is dropped and counted, the process's subscribers are
    declared again, and they go on receiving, once each."""
    inbox = Inbox()
    hub.subscribe("robot/*/report", Report, inbox)
    with Bus(namespace, connect=hub.endpoints()) as other:
        send_until(other, inbox, lambda: report(1), lambda items: len(items) >= 1)
        # as Zenoh's misdelivery would hand it over: past `publish`, which refuses the wrong type
        other.session.put(other.key("robot/obs1/report"), encode(stray))
        deadline = time.monotonic() + WAIT
        while hub.renewed < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert hub.renewed == 1
        time.sleep(0.5)  # the new declaration reaches the other session
        other.publish("robot/obs1/report", report(2))
        assert inbox.wait(lambda items: any(m.step == 2 for _, m in items))
        time.sleep(0.3)  # a second copy, if the old subscriber were still there
    assert hub.dropped[f"{namespace}/robot/obs1/report"] == 1
    assert [m.step for _, m in inbox.items].count(2) == 1


def test_garbage_is_dropped_and_counted_and_the_bus_goes_on(hub, namespace):
    inbox = Inbox()
    hub.subscribe("robot/*/report", Report, inbox)
    with Bus(namespace, connect=hub.endpoints()) as other:
        send_until(other, inbox, lambda: report(1), lambda items: len(items) >= 1)
        for junk in (b"", b"\xff\x00", b"garbage" * 10, b"\x93\x01\x02\x03"):
            other.session.put(other.key("robot/obs1/report"), junk)
        other.publish("robot/obs1/report", report(2))
        assert inbox.wait(lambda items: any(m.step == 2 for _, m in items))
    assert hub.dropped[f"{namespace}/robot/obs1/report"] == 4
    assert [m.step for _, m in inbox.items].count(2) == 1


def test_two_namespaces_never_cross(hub, namespace):
    inbox = Inbox()
    hub.subscribe("robot/*/report", Report, inbox)
    with (
        Bus(f"{namespace}-other", connect=hub.endpoints()) as stranger,
        Bus(namespace, connect=hub.endpoints()) as friend,
    ):
        for _ in range(20):
            stranger.publish("robot/obs1/report", report(99))
        send_until(friend, inbox, lambda: report(1), lambda items: len(items) >= 1)
        for _ in range(20):
            stranger.publish("robot/obs1/report", report(99))
        friend.publish("robot/obs1/report", report(3))
        assert inbox.wait(lambda items: any(m.step == 3 for _, m in items))
    assert all(m.step != 99 for _, m in inbox.items)


CHILD = """
import sys, time
from base.bus import Bus
with Bus(sys.argv[1], connect=[sys.argv[2]]) as bus:
    bus.token("obs9")
    print("ready", flush=True)
    time.sleep(60)
"""


def test_a_killed_process_drops_out_of_liveliness(hub, namespace):
    changes = Inbox()
    hub.watch_alive(changes)
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, namespace, hub.endpoints()[0]],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "ready"
        assert changes.wait(lambda items: ("obs9", True) in items)
        child.kill()
        killed = time.monotonic()
        assert changes.wait(lambda items: ("obs9", False) in items)
        print(f"liveliness saw the SIGKILL after {1e3 * (time.monotonic() - killed):.1f} ms")
    finally:
        child.kill()
        child.wait(timeout=WAIT)


def test_a_bad_namespace_is_refused():
    with pytest.raises(ValueError, match="namespace"):
        Bus("a/*")
