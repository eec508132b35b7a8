"""rmw_zenoh's wire format (ROS 2 Jazzy and later), as its sources describe it
(`rmw_zenoh_cpp/src/detail/liveliness_utils.cpp`, `docs/design.md`; shared/notes/ros2.md).
Pure: names, keys and bytes, no session.

- A topic's samples go on `<domain>/<topic without its leading slash>/<type>/<hash>`, the type
  written the DDS way (`nav_msgs::msg::dds_::OccupancyGrid_`) and the hash REP 2011's RIHS01.
- Graph discovery is by liveliness tokens under `@ros2_lv/<domain>/<session id>/<node id>/
  <entity id>/<kind>/<enclave>/<namespace>/<node name>`, a publisher's (`MP`) followed by
  its topic, type, hash and QoS; a `/` inside a part is written `%`, and an empty part `%`.
- Every sample carries an attachment, zenoh-ext serialized: its sequence number and source
  timestamp (ns) as int64, and its publisher's 16-byte GID.
- The payload is CDR with its 4-byte encapsulation header.

The QoS part is written out whole (reliability : durability : history,depth : deadline :
lifespan : liveliness,lease), where rmw_zenoh elides what equals its own default: a reader
takes an explicit value as it is, whatever its defaults.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

from zenoh.ext import Int64, z_serialize

ADMIN = "@ros2_lv"
#: RMW_DURATION_INFINITE, as (sec, nsec)
INFINITE = (9223372036, 854775807)
# rmw's enum values (rmw/types.h)
RELIABLE, TRANSIENT_LOCAL, VOLATILE, KEEP_LAST, AUTOMATIC = 1, 1, 2, 1, 1


def dds_type(msgtype: str) -> str:
    """`nav_msgs/msg/OccupancyGrid` → `nav_msgs::msg::dds_::OccupancyGrid_`."""
    package, kind, name = msgtype.split("/")
    return f"{package}::{kind}::dds_::{name}_"


def mangle(name: str) -> str:
    """A name as one part of a liveliness key: `/` → `%`; nothing → `%`."""
    return name.replace("/", "%") or "%"


def topic_key(domain: int, topic: str, msgtype: str, type_hash: str) -> str:
    return f"{domain}/{topic.strip('/')}/{dds_type(msgtype)}/{type_hash}"


def qos_text(latched: bool, depth: int) -> str:
    """Reliable, keep last `depth`, transient local when `latched` else volatile, no deadline,
    no lifespan, automatic liveliness: every field written."""
    infinite = f"{INFINITE[0]},{INFINITE[1]}"
    durability = TRANSIENT_LOCAL if latched else VOLATILE
    return (
        f"{RELIABLE}:{durability}:{KEEP_LAST},{depth}:{infinite}:{infinite}:{AUTOMATIC},{infinite}"
    )


@dataclass(frozen=True)
class Node:
    """A ROS 2 node on a Zenoh session (`zid`: its id as a string)."""

    domain: int
    zid: str
    nid: int
    name: str
    namespace: str = "/"
    enclave: str = "/"

    def _head(self, eid: int, kind: str) -> str:
        parts = [ADMIN, str(self.domain), self.zid, str(self.nid), str(eid), kind]
        parts += [mangle(self.enclave), mangle(self.namespace), mangle(self.name)]
        return "/".join(parts)

    def token(self) -> str:
        """The node's own liveliness token (`NN`)."""
        return self._head(self.nid, "NN")

    def publisher_token(
        self, eid: int, topic: str, msgtype: str, type_hash: str, latched: bool, depth: int
    ) -> str:
        """A publisher's liveliness token (`MP`)."""
        tail = [mangle(topic), dds_type(msgtype), type_hash, qos_text(latched, depth)]
        return "/".join([self._head(eid, "MP"), *tail])


def gid(token: str) -> bytes:
    """A publisher's 16-byte GID: a hash of its liveliness token (rmw_zenoh hashes the token
    too, with XXH3; any stable 16 bytes serve, subscribers only compare them)."""
    return hashlib.blake2b(token.encode(), digest_size=16).digest()


def attachment(seq: int, stamp_ns: int, publisher: bytes) -> bytes:
    """What every sample carries: sequence number, source timestamp, the publisher's GID."""
    return z_serialize((Int64(seq), Int64(stamp_ns), publisher)).to_bytes()
