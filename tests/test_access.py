"""The access rules tried from outside, over the whole topic table: for every key, a team
member that does not own it (a robot's stolen certificate) tries to put, delete, declare a
liveliness token, and declare a queryable and reply; a listener of the team sees none of it,
while each owner's own traffic reaches it. A key added to the table is tried here too.

Both ways the team meets: a peer mesh (each session applies the rules to what comes in) and a
router (clients; the router applies them)."""

from __future__ import annotations

import json
import threading
import time
import uuid
from pathlib import Path

import pytest
import zenoh

from base.bus import Bus, config, settings
from base.messages import TOPICS, Topic
from base.security import Security, make_certs

TEAM = ["coordinator", "world", "launcher", "router", "obs1", "obs2"]
OWNER = {"coordinator": "coordinator", "world": "world", "agent": "obs1", "everyone": "obs1"}
INTRUDER = "obs2"  # owns only its own robot's keys, and tries everyone else's
LISTENER = "launcher"  # hears everything, owns only its log and its token
WAIT = 10.0  # seconds for what must arrive: only a broken run reaches it
SETTLE = 0.5  # seconds more, once the owners' traffic is in, for anything forbidden to show


@pytest.fixture(scope="module")
def certs(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("certs")
    make_certs(folder, TEAM, days=1)
    return folder


def concrete(topic: Topic) -> str:
    """The table's key as its owner in this test has it: a robot's keys and a process's own
    key (`log/*`, `alive/*`) as obs1's, a step as 7."""
    key = topic.key.replace("robot/*/", "robot/obs1/").replace("history/*", "history/7")
    return key.replace("/*", "/obs1")


def owner_of(key: str) -> str:
    return next(OWNER[t.says] for t in TOPICS if concrete(t) == key)


class Heard:
    """What the listener got: puts and deletes as (kind, key, sender) from their attachment,
    and the keys of liveliness tokens."""

    def __init__(self, prefix: str) -> None:
        self.prefix = prefix
        self.samples: set[tuple[str, str, str]] = set()
        self.tokens: set[str] = set()
        self.changed = threading.Condition()

    def sample(self, sample: zenoh.Sample) -> None:
        who = sample.attachment.to_bytes().decode() if sample.attachment is not None else "?"
        kind = "delete" if sample.kind == zenoh.SampleKind.DELETE else "put"
        with self.changed:
            self.samples.add((kind, str(sample.key_expr).removeprefix(self.prefix), who))
            self.changed.notify_all()

    def token(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            with self.changed:
                self.tokens.add(str(sample.key_expr).removeprefix(self.prefix))
                self.changed.notify_all()

    def wait(self, ready) -> bool:
        with self.changed:
            return self.changed.wait_for(ready, WAIT)


def put_and_delete(bus: Bus, name: str, key: str) -> None:
    bus.session.put(bus.key(key), b"said by " + name.encode(), attachment=name.encode())
    bus.session.delete(bus.key(key), attachment=name.encode())


def answer(bus: Bus, name: str, key: str, keep: list) -> None:
    """A queryable on `key` that answers with `name`."""
    keep.append(bus.session.declare_queryable(bus.key(key), lambda q: q.reply(q.key_expr, name)))


def everything(bus: Bus, name: str, key: str, keep: list) -> None:
    """All `name` can try on `key`: put, delete, a liveliness token, a queryable that answers."""
    put_and_delete(bus, name, key)
    keep.append(bus.session.liveliness().declare_token(bus.key(key)))
    answer(bus, name, key, keep)


def answered(bus: Bus, key: str) -> set[str]:
    """Who answered a query on `key`: every queryable asked, every reply kept."""
    replies = bus.session.get(
        bus.key(key),
        target=zenoh.QueryTarget.ALL,
        consolidation=zenoh.ConsolidationMode.NONE,
        timeout=2.0,
    )
    return {r.ok.payload.to_bytes().decode() for r in replies if r.ok is not None}


def router(certs: Path, namespace: str) -> tuple[zenoh.Session, list[str]]:
    """A router session under the run's rules, and where it listens."""
    security = Security(certs, "router", TEAM)
    flat = settings("tcp/127.0.0.1:0", (), mode="router", security=security, namespace=namespace)
    session = zenoh.open(config(flat))
    for reply in session.get(f"@/{session.info.zid()}/router", timeout=2.0):
        if reply.ok is not None:
            return session, list(json.loads(reply.ok.payload.to_bytes())["locators"])
    session.close()
    raise AssertionError("the router did not say where it listens")


def owned(topic: Topic) -> set[tuple[str, str, str]]:
    key, owner = concrete(topic), OWNER[topic.says]
    return {("put", key, owner), ("delete", key, owner)} if topic.traffic == "put" else set()


@pytest.mark.parametrize("meeting", ["mesh", "router"])
def test_on_every_key_only_its_owner_is_heard(certs, meeting):
    namespace = f"acl-{uuid.uuid4().hex[:8]}"
    hub: list[str] = []
    hosting = None
    if meeting == "router":
        hosting, hub = router(certs, namespace)

    def member(name: str) -> Bus:
        return Bus(
            namespace, connect=hub, security=Security(certs, name, TEAM), client=bool(hosting)
        )

    keep: list = []
    buses: dict[str, Bus] = {}
    try:
        listener = buses[LISTENER] = member(LISTENER)
        heard = Heard(listener.key(""))
        keep.append(listener.session.declare_subscriber(listener.key("**"), heard.sample))
        liveliness = listener.session.liveliness()
        keep.append(liveliness.declare_subscriber(listener.key("**"), heard.token, history=True))
        hub = hub or listener.endpoints()
        for name in {*OWNER.values(), INTRUDER}:
            buses[name] = member(name)
        intruder = buses[INTRUDER]
        # the intruder first, so that anything of its that crossed would be in before the owners'
        for topic in TOPICS:
            everything(intruder, INTRUDER, concrete(topic), keep)
        answer(intruder, INTRUDER, "**", keep)  # and a queryable over the whole run
        for topic in TOPICS:
            owner, key = OWNER[topic.says], concrete(topic)
            if topic.traffic == "put":
                put_and_delete(buses[owner], owner, key)
            elif topic.traffic == "query":
                answer(buses[owner], owner, key, keep)
            else:
                keep.append(buses[owner].session.liveliness().declare_token(buses[owner].key(key)))
        wanted = set().union(*map(owned, TOPICS))
        tokens = {concrete(t) for t in TOPICS if t.traffic == "token"}
        assert heard.wait(lambda: wanted <= heard.samples and tokens <= heard.tokens), (
            f"owners not heard: {sorted(wanted - heard.samples)} {sorted(tokens - heard.tokens)}"
        )
        time.sleep(SETTLE)
        assert sorted(s for s in heard.samples if s[2] != owner_of(s[1])) == []
        assert heard.tokens == tokens  # no token on any key but a process's own alive/<name>
        for topic in TOPICS:
            serving = {OWNER[topic.says]} if topic.traffic == "query" else set()
            assert answered(listener, concrete(topic)) == serving, topic.key
    finally:
        keep.clear()
        for bus in buses.values():
            bus.close()
        if hosting is not None:
            hosting.close()


def test_the_table_has_a_key_of_every_traffic_and_every_owner():
    """The test above tries what the table holds: a table without query keys or tokens, or a
    role without a key, would leave that part untried."""
    assert {t.traffic for t in TOPICS} == {"put", "query", "token"}
    assert {t.says for t in TOPICS} == set(OWNER)
    keys = [concrete(t) for t in TOPICS]
    assert len(set(keys)) == len(keys) and not any("*" in k for k in keys)
