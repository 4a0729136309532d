"""ROS 2 over rmw_zenoh, on the agent's own Zenoh session (rmw_zenoh docs/design.md).

A ROS 2 node that runs rmw_zenoh_cpp speaks plain Zenoh, so a robot agent can
join its graph without ROS installed. What this module writes follows
rmw_zenoh's design document:

- Topic key expressions ``<domain_id>/<fully_qualified_name>/<type_name>/<type_hash>``,
  e.g. ``0/rover1/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45...``:
  the fully qualified name without its leading slash, the DDS type name
  (``pkg::msg::dds_::Type_``) and the REP-2011 RIHS01 type hash (``rosbags``
  computes it from the distribution's message definitions; Humble has none and
  rmw_zenoh there writes ``TypeHashNotSupported``).
- Payloads in CDR (little-endian, with the 4-byte encapsulation header),
  serialised and read by ``rosbags``.
- Every put carries rmw_zenoh's attachment, serialised with ``zenoh.ext`` as
  rmw_zenoh's ``AttachmentData`` does: int64 sequence number, int64 source
  timestamp (ns since the epoch), then the 16-byte publisher GID as a sequence
  (a one-byte length, 16, then the bytes): 33 bytes.
- Liveliness tokens for the node and for each publisher and subscription, so
  ``ros2 node list`` / ``ros2 topic list`` see them:
  ``@ros2_lv/<domain>/<zid>/<node_id>/<node_id>/NN/<enclave>/<namespace>/<node>`` and
  ``@ros2_lv/<domain>/<zid>/<node_id>/<entity_id>/MP|MS/<enclave>/<namespace>/<node>/
  <topic>/<type_name>/<type_hash>/<qos>``, names mangled (``/`` -> ``%``, ``%`` when
  empty), QoS in rmw_zenoh's compact form relative to its defaults
  (reliable, volatile, keep-last 42): keep-last 10 is ``::,10:,:,:,,``.
- An entity's GID is XXH3-128 of its liveliness key expression (low 64 bits
  first), as rmw_zenoh computes it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import xxhash
import zenoh
from rosbags.typesys import Stores, get_typestore
from zenoh.ext import Int64, z_deserialize, z_serialize

ADMIN_SPACE = "@ros2_lv"
NO_TYPE_HASH = "TypeHashNotSupported"   # what rmw_zenoh writes on Humble
GID_SIZE = 16
# ROS 2 distribution -> rosbags type store (message definitions, hence type hashes)
DISTROS = {"humble": Stores.ROS2_HUMBLE, "jazzy": Stores.ROS2_JAZZY, "kilted": Stores.ROS2_KILTED}
DEFAULT_DISTRO = "jazzy"
RELIABLE_KEEP_LAST_10 = "::,10:,:,:,,"           # rclcpp::QoS(10): reliable, volatile, keep last 10
BEST_EFFORT_KEEP_LAST_5 = "2::,5:,:,:,,"         # rclcpp::SensorDataQoS()


class RosError(ValueError):
    """A ROS 2 name, type or payload that cannot be used; the message says which."""


def dds_type_name(ros_type: str) -> str:
    """``geometry_msgs/msg/Twist`` -> ``geometry_msgs::msg::dds_::Twist_``."""
    parts = ros_type.split("/")
    if len(parts) != 3:
        raise RosError(f"{ros_type!r}: expected a type name like geometry_msgs/msg/Twist")
    pkg, kind, name = parts
    return f"{pkg}::{kind}::dds_::{name}_"


def mangle(name: str) -> str:
    """rmw_zenoh's mangle_name: every '/' becomes '%'; an empty name is '%'."""
    return name.replace("/", "%") if name else "%"


def fully_qualified(namespace: str, topic: str) -> str:
    """A topic name resolved in a namespace: ``/rover1`` + ``cmd_vel`` -> ``/rover1/cmd_vel``."""
    if topic.startswith("/"):
        return topic
    ns = namespace.rstrip("/")
    return f"{ns}/{topic}" if ns else f"/{topic}"


def check_namespace(ns: str) -> str:
    """A ROS 2 namespace: absolute, tokens of letters, digits and '_' (design: topic_and_service_names)."""
    if ns in ("", "/"):
        return "/"
    if not ns.startswith("/") or ns.endswith("/") or "//" in ns:
        raise RosError(f"--ros-namespace {ns!r}: expected an absolute name like /rover1")
    for tok in ns[1:].split("/"):
        if not tok or not (tok[0].isalpha() or tok[0] == "_") or not all(c.isalnum() or c == "_" for c in tok):
            raise RosError(f"--ros-namespace {ns!r}: {tok!r} is not a name token "
                           "(letters, digits, '_', not starting with a digit)")
    return ns


def attachment(seq: int, t_ns: int, gid: bytes) -> bytes:
    """rmw_zenoh's AttachmentData: int64 seq, int64 source timestamp, the GID as a sequence."""
    return z_serialize((Int64(seq), Int64(t_ns), bytes(gid))).to_bytes()


def read_attachment(data: bytes) -> tuple[int, int, bytes]:
    try:
        seq, t_ns, gid = z_deserialize(tuple[Int64, Int64, bytes], zenoh.ZBytes(data))
    except Exception as e:  # zenoh raises ZDeserializeError, or a TypeError on short input
        raise RosError(f"attachment: not rmw_zenoh's layout ({type(e).__name__}: {e})") from None
    return int(seq), int(t_ns), bytes(gid)


def gid_of(liveliness_key: str) -> bytes:
    """XXH3-128 of the liveliness key expression, low 64 bits then high 64 bits, little-endian."""
    h = xxhash.xxh3_128_intdigest(liveliness_key.encode())
    return (h & (2**64 - 1)).to_bytes(8, "little") + (h >> 64).to_bytes(8, "little")


def stamp_ns(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def yaw_of(q) -> float:
    """Heading (rad) of a geometry_msgs/Quaternion."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


@dataclass(frozen=True)
class Topic:
    name: str          # fully qualified
    ros_type: str
    key: str           # the data key expression
    type_name: str
    type_hash: str


class RosNode:
    """One ROS 2 node on a Zenoh session: its token, its publishers' and subscriptions' tokens."""

    def __init__(self, session: zenoh.Session, name: str, namespace: str = "/", domain: int = 0,
                 distro: str = DEFAULT_DISTRO, enclave: str = "/",
                 subscribe_raw: Callable[[str, Callable[[zenoh.Sample], None]], None] | None = None):
        """``subscribe_raw(key, callback)`` declares a data subscriber (an Agent's, which counts
        samples and keeps a failing callback from killing the agent); default: on the session."""
        if distro not in DISTROS:
            raise RosError(f"--ros-distro {distro!r}: choose from {', '.join(DISTROS)}")
        if not 0 <= domain <= 232:
            raise RosError(f"--ros-domain {domain}: must be in [0, 232]")
        self.session, self.name, self.domain, self.distro = session, name, domain, distro
        self.namespace = check_namespace(namespace)
        self.enclave = enclave
        self.types = get_typestore(DISTROS[distro])
        self.zid = str(session.info.zid())
        self.node_id = 0
        self._ids = itertools.count(1)
        self._decls: list[Any] = []   # tokens, publishers, subscribers: alive as long as the node
        self._subscribe_raw = subscribe_raw or (
            lambda key, fn: self._decls.append(session.declare_subscriber(key, fn)))
        self.node_token = self._token(self.node_id, "NN")
        self._decls.append(session.liveliness().declare_token(self.node_token))

    def _prefix(self, entity_id: int, kind: str) -> str:
        ns = "%" if self.namespace == "/" else mangle(self.namespace)
        return "/".join((ADMIN_SPACE, str(self.domain), self.zid, str(self.node_id), str(entity_id), kind,
                         mangle(self.enclave), ns, mangle(self.name)))

    def _token(self, entity_id: int, kind: str, topic: Topic | None = None, qos: str = "") -> str:
        base = self._prefix(entity_id, kind)
        if topic is None:
            return base
        return "/".join((base, mangle(topic.name), topic.type_name, topic.type_hash, qos))

    def topic(self, name: str, ros_type: str) -> Topic:
        fq = fully_qualified(self.namespace, name)
        try:
            type_hash = NO_TYPE_HASH if self.distro == "humble" else self.types.hash_rihs01(ros_type)
        except KeyError:
            raise RosError(f"{ros_type}: not a {self.distro} message type") from None
        type_name = dds_type_name(ros_type)
        key = "/".join((str(self.domain), fq.strip("/"), type_name, type_hash))
        return Topic(fq, ros_type, key, type_name, type_hash)

    def publisher(self, name: str, ros_type: str, qos: str = RELIABLE_KEEP_LAST_10) -> RosPublisher:
        t = self.topic(name, ros_type)
        token = self._token(next(self._ids), "MP", t, qos)
        pub = RosPublisher(self, t, gid_of(token))
        self._decls += [self.session.liveliness().declare_token(token), pub._pub]
        return pub

    def subscribe(self, name: str, ros_type: str, handler: Callable[[Any, int, zenoh.Sample], None],
                  qos: str = RELIABLE_KEEP_LAST_10) -> Topic:
        """handler(message, source_timestamp_ns or 0, sample) for each sample that decodes."""
        t = self.topic(name, ros_type)
        token = self._token(next(self._ids), "MS", t, qos)

        def on_sample(sample: zenoh.Sample) -> None:
            msg = self.types.deserialize_cdr(sample.payload.to_bytes(), t.ros_type)
            att = sample.attachment
            t_ns = read_attachment(att.to_bytes())[1] if att is not None else 0
            handler(msg, t_ns, sample)

        self._subscribe_raw(t.key, on_sample)
        self._decls.append(self.session.liveliness().declare_token(token))
        return t



class RosPublisher:
    def __init__(self, node: RosNode, topic: Topic, gid: bytes):
        self.node, self.topic, self.gid = node, topic, gid
        self.seq = 0
        self._pub = node.session.declare_publisher(topic.key, express=True)

    def put(self, msg: Any, t_ns: int) -> None:
        self.seq += 1
        payload = self.node.types.serialize_cdr(msg, self.topic.ros_type)
        self._pub.put(bytes(payload), attachment=attachment(self.seq, t_ns, self.gid))
