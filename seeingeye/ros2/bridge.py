"""The live bridge to ROS 2: the mission's topics (`topics`) in rmw_zenoh's wire format (`rmw`).

    python -m seeingeye.ros2.bridge --config run.json --namespace NS --connect EP \
        --ros2 tcp/127.0.0.1:7447 [--domain 0]

It hears the mission on our bus like any member and, on a second Zenoh session (a peer that
connects to rmw_zenoh's router, as every ROS 2 process with rmw_zenoh does), announces one
node, `/seeingeye_bridge`, and a publisher per topic with liveliness tokens, and publishes each
message as CDR with rmw_zenoh's attachment. Latched topics (`/map`, `/tf_static`, `/goal`,
`/rosout`) are advanced publishers with a cache of their depth, which a late subscriber's
history query reads, as rmw_zenoh's transient local.

It never slows the mission: what it hears goes into a bounded queue (the oldest dropped, and
counted, when a slow ROS 2 side lets it fill) and a thread of its own converts and publishes,
with congestion control DROP; the ROS 2 side may be absent (its session retries in the
background).
"""

from __future__ import annotations

import argparse
import json
import logging
import threading
import time
from collections import Counter, deque
from typing import Any

import zenoh
from zenoh import ext

from base import logs
from base.bus import Bus, bus_arguments, watch_end
from base.launchfile import LaunchConfig
from base.logs import logger
from base.messages import Drive, Frame, KnownMap, Log, Mission, Plan, Pose, Report
from base.stopping import leave_on
from seeingeye.ros2 import rmw
from seeingeye.ros2.topics import Ros2View, Topic, topic
from seeingeye.ros2.types import cdr, rihs01

log = logger("bridge")
NODE = "seeingeye_bridge"
QUEUE = 4096  # messages waiting for the ROS 2 side; beyond, the oldest go
LINGER = 1.0  # seconds after the mission's end, for its last messages
#: what the bridge hears on our bus
HEARD: list[tuple[str, type]] = [
    ("robot/*/pose", Pose),
    ("robot/*/truth", Pose),
    ("robot/*/drive", Drive),
    ("robot/*/report", Report),
    ("map", KnownMap),
    ("plan", Plan),
    ("mission", Mission),
    ("camera/frame", Frame),
    ("log/*", Log),
]


def topics_of(config: LaunchConfig) -> list[Topic]:
    """Every topic this mission publishes, announced from the start."""
    names = ["/map", "/tf", "/markers", "/rosout"]
    names += ["/goal"] if config.goal is not None else []
    if config.camera != "perfect":
        names += ["/tf_static", "/camera/image/compressed"]
    truth = config.camera != "perfect" or config.pose_noise > 0
    for robot in config.robots:
        names.append(f"/{robot.id}/pose")
        names += [f"/{robot.id}/true_pose"] if truth else []
        names += [f"/{robot.id}/cmd_vel"] if config.kind.wheels or robot.port else []
        if robot.role == "observer":
            names += [f"/{robot.id}/plan", f"/{robot.id}/target"]
    return [topic(n) for n in names]


class Ros2Side:
    """The ROS 2 session: the node, a publisher (and its token) per topic, the attachments."""

    def __init__(self, session: zenoh.Session, domain: int) -> None:
        self.session = session
        self.domain = domain
        self.node = rmw.Node(domain, str(session.zid()), 0, NODE)
        self.tokens = [session.liveliness().declare_token(self.node.token())]
        self.publishers: dict[str, tuple[Any, bytes, list[int]]] = {}  # name: pub, gid, [seq]
        self.sent: Counter[str] = Counter()

    def declare(self, t: Topic) -> None:
        if t.name in self.publishers:
            return
        digest = rihs01(t.msgtype)
        eid = len(self.publishers) + 1
        token = self.node.publisher_token(eid, t.name, t.msgtype, digest, t.latched, t.depth)
        key = rmw.topic_key(self.domain, t.name, t.msgtype, digest)
        publisher = ext.declare_advanced_publisher(
            self.session,
            key,
            encoding=zenoh.Encoding("application/cdr"),
            congestion_control=zenoh.CongestionControl.DROP,  # a slow ROS 2 side: drop there
            cache=ext.CacheConfig(t.depth) if t.latched else None,
            publisher_detection=True,
        )
        self.tokens.append(self.session.liveliness().declare_token(token))
        self.publishers[t.name] = (publisher, rmw.gid(token), [0])

    def publish(self, t: Topic, message: Any, stamp: float) -> None:
        self.declare(t)
        publisher, gid, seq = self.publishers[t.name]
        seq[0] += 1
        attachment = rmw.attachment(seq[0], time.time_ns(), gid)
        publisher.put(cdr(message, t.msgtype), attachment=attachment)
        self.sent[t.name] += 1

    def close(self) -> None:
        for token in self.tokens:
            token.undeclare()
        for publisher, _gid, _seq in self.publishers.values():
            publisher.undeclare()


class Bridge:
    """Our messages in, ROS 2 messages out, through a bounded queue and a thread."""

    def __init__(self, side: Ros2Side, roles: dict[str, str], namespace: str) -> None:
        self.side = side
        self.prefix = namespace.rstrip("/") + "/"
        self.view = Ros2View(roles)
        self.queue: deque[tuple[str, object, float]] = deque(maxlen=QUEUE)
        self.heard = 0
        self.dropped = 0
        self.failed = 0
        self.ready = threading.Condition()
        self.stopping = False

    def hear(self, key: str, message: object) -> None:
        """From Zenoh's threads: in the queue and back at once."""
        relative = key.removeprefix(self.prefix)
        with self.ready:
            if len(self.queue) == self.queue.maxlen:
                self.dropped += 1
            self.queue.append((relative, message, time.time()))
            self.heard += 1
            self.ready.notify()

    def run(self) -> None:
        while True:
            with self.ready:
                while not self.queue and not self.stopping:
                    self.ready.wait(0.5)
                if not self.queue and self.stopping:
                    return
                key, message, when = self.queue.popleft()
            try:
                for item in self.view.take(key, message, when):
                    self.side.publish(item.topic, item.message, item.stamp)
            except Exception:  # a message we cannot convert: said once, counted, the rest go on
                self.failed += 1
                if self.failed == 1:
                    log.exception("cannot bridge a message on %s (counted from now on)", key)

    def stop(self) -> None:
        with self.ready:
            self.stopping = True
            self.ready.notify()


def ros2_session(connect: str, listen: str) -> zenoh.Session:
    """A peer that meets rmw_zenoh's router at `connect` (gossip does the rest), as
    rmw_zenoh's own sessions do; multicast scouting off."""
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("peer"))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("timestamping/enabled", "true")  # the advanced publishers' caches want it
    conf.insert_json5("connect/endpoints", json.dumps(connect.split(",")))
    conf.insert_json5("listen/endpoints", json.dumps([listen]))
    return zenoh.open(conf)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m seeingeye.ros2.bridge")
    bus_arguments(parser)
    parser.add_argument("--ros2", default="tcp/127.0.0.1:7447", help="rmw_zenoh's router")
    parser.add_argument("--domain", type=int, default=0, help="ROS_DOMAIN_ID (0)")
    logs.add_argument(parser)
    args = parser.parse_args(argv)
    logs.setup("bridge", args.log_level)
    leave_on(lambda: SystemExit(0))
    config = LaunchConfig.read_json(args.config)
    roles = {r.id: r.role for r in config.robots}
    session = ros2_session(args.ros2, args.listen)
    side = Ros2Side(session, args.domain)
    bridge = Bridge(side, roles, args.namespace)
    worker = threading.Thread(target=bridge.run, name="bridge", daemon=True)
    try:
        for t in topics_of(config):
            side.declare(t)
        worker.start()
        with Bus.of_process(args, "bridge") as bus:
            logging.getLogger().addHandler(bus.log_handler("bridge"))
            for suffix, kind in HEARD:
                bus.subscribe(suffix, kind, bridge.hear)
            bus.token("bridge")
            log.info(
                "ROS 2 domain %d at %s: node /%s, %d topics",
                args.domain,
                args.ros2,
                NODE,
                len(side.publishers),
            )
            ended = threading.Event()
            watch_end(bus, ended)
            ended.wait()
            time.sleep(LINGER)
    finally:
        bridge.stop()
        if worker.is_alive():
            worker.join(timeout=5.0)
        log.info(
            "bridged %d messages as %d ROS 2 messages (%d dropped for a slow ROS 2 side, "
            "%d not convertible)",
            bridge.heard,
            sum(side.sent.values()),
            bridge.dropped,
            bridge.failed,
        )
        side.close()
        session.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
