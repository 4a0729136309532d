"""A fake ROS 2 robot speaking rmw_zenoh's wire format, written from rmw_zenoh's
docs/design.md and independently of robot_agents/ros2.py: its own key
expressions, its own attachment packing (struct, not zenoh.ext), rosbags for CDR.

It publishes ``sensor_msgs/LaserScan`` on ``<ns>/scan`` (a wall ``wall_m``
ahead: every ray within +-60 degrees of x hits it, the others see nothing) and
``nav_msgs/Odometry`` on ``<ns>/odom`` (its pose integrated from the last
Twist it got), both at ``hz``, and records every ``geometry_msgs/Twist`` that
arrives on ``<ns>/cmd_vel``: receipt time, the attachment's fields, the decoded
message and the raw bytes.
"""

from __future__ import annotations

import json
import math
import struct
import threading
import time
from dataclasses import dataclass

import zenoh
from rosbags.typesys import Stores, get_typestore

TYPES = get_typestore(Stores.ROS2_JAZZY)
# design.md, Publishers: int64 LE sequence number, int64 LE timestamp, 1-byte GID length (16), 16 bytes
ATTACHMENT = struct.Struct("<qqB16s")


def data_key(domain: int, namespace: str, topic: str, ros_type: str) -> str:
    """design.md: <domain_id>/<fully_qualified_name>/<type_name>/<type_hash>."""
    pkg, sub, name = ros_type.split("/")
    fq = "/".join(p for p in (namespace.strip("/"), topic) if p)
    return f"{domain}/{fq}/{pkg}::{sub}::dds_::{name}_/{TYPES.hash_rihs01(ros_type)}"


def pack_attachment(seq: int, t_ns: int, gid: bytes) -> bytes:
    return ATTACHMENT.pack(seq, t_ns, 16, gid)


def unpack_attachment(data: bytes) -> tuple[int, int, int, bytes]:
    if len(data) != ATTACHMENT.size:
        raise AssertionError(f"attachment is {len(data)} bytes, rmw_zenoh's is {ATTACHMENT.size}")
    return ATTACHMENT.unpack(data)


@dataclass
class TwistRecord:
    rx_ns: int
    seq: int
    t_ns: int
    gid_len: int
    gid: bytes
    linear_x: float
    angular_z: float
    key: str
    payload: bytes


def _stamp(t_ns: int):
    T = TYPES.types
    return T["builtin_interfaces/msg/Time"](sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


class FakeRos2Robot:
    def __init__(self, port: int, namespace: str = "/rover1", domain: int = 0, wall_m: float = 5.0,
                 hz: float = 20.0):
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
        conf.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
        conf.insert_json5("scouting/multicast/enabled", "false")
        self.session = zenoh.open(conf)
        self.namespace, self.domain, self.hz = namespace, domain, hz
        self.wall_m = wall_m
        self.lock = threading.Lock()
        self.twists: list[TwistRecord] = []
        self.bad: list[str] = []
        self.x = self.y = self.yaw = 0.0
        self.v = self.w = 0.0
        self.gid = bytes(range(16))
        self.cmd_vel_key = data_key(domain, namespace, "cmd_vel", "geometry_msgs/msg/Twist")
        self._pubs = {t: self.session.declare_publisher(data_key(domain, namespace, t, ty))
                      for t, ty in (("scan", "sensor_msgs/msg/LaserScan"), ("odom", "nav_msgs/msg/Odometry"))}
        self._sub = self.session.declare_subscriber(self.cmd_vel_key, self._on_twist)
        self._seq = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _on_twist(self, s: zenoh.Sample) -> None:
        rx = time.time_ns()
        try:
            payload = s.payload.to_bytes()
            m = TYPES.deserialize_cdr(payload, "geometry_msgs/msg/Twist")
            seq, t_ns, n, gid = unpack_attachment(s.attachment.to_bytes())
        except Exception as e:
            with self.lock:
                self.bad.append(f"{type(e).__name__}: {e}")
            return
        with self.lock:
            self.v, self.w = m.linear.x, m.angular.z
            self.twists.append(TwistRecord(rx, seq, t_ns, n, gid, m.linear.x, m.angular.z,
                                           str(s.key_expr), payload))

    def _put(self, topic: str, msg, ros_type: str, t_ns: int) -> None:
        self._seq += 1
        self._pubs[topic].put(bytes(TYPES.serialize_cdr(msg, ros_type)),
                              attachment=pack_attachment(self._seq, t_ns, self.gid))

    def _scan(self, t_ns: int):
        T = TYPES.types
        n, a0, da = 360, -math.pi, 2 * math.pi / 360
        ranges = []
        for i in range(n):
            a = a0 + i * da
            ranges.append(self.wall_m / math.cos(a) if abs(a) <= math.radians(60) else math.inf)
        import numpy as np
        return T["sensor_msgs/msg/LaserScan"](
            header=T["std_msgs/msg/Header"](stamp=_stamp(t_ns), frame_id="base_scan"),
            angle_min=a0, angle_max=a0 + (n - 1) * da, angle_increment=da, time_increment=0.0,
            scan_time=1.0 / self.hz, range_min=0.12, range_max=12.0,
            ranges=np.asarray(ranges, np.float32), intensities=np.zeros(0, np.float32))

    def _odom(self, t_ns: int):
        T = TYPES.types
        import numpy as np
        q = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(self.yaw / 2), w=math.cos(self.yaw / 2))
        pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=self.x, y=self.y, z=0.0),
                                           orientation=q)
        vec = T["geometry_msgs/msg/Vector3"]
        twist = T["geometry_msgs/msg/Twist"](linear=vec(x=self.v, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=self.w))
        return T["nav_msgs/msg/Odometry"](
            header=T["std_msgs/msg/Header"](stamp=_stamp(t_ns), frame_id="odom"), child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)))

    def _run(self) -> None:
        period = 1.0 / self.hz
        while not self._stop.wait(period):
            t = time.time_ns()
            with self.lock:
                self.yaw += self.w * period
                self.x += self.v * period * math.cos(self.yaw)
                self.y += self.v * period * math.sin(self.yaw)
                scan, odom = self._scan(t), self._odom(t)
            self._put("scan", scan, "sensor_msgs/msg/LaserScan", t)
            self._put("odom", odom, "nav_msgs/msg/Odometry", t)

    def liveliness(self, timeout: float = 2.0) -> list[str]:
        """Every rmw_zenoh liveliness token in this domain."""
        return sorted(str(r.ok.key_expr) for r in self.session.liveliness().get(f"@ros2_lv/{self.domain}/**",
                                                                                timeout=timeout)
                      if r.ok is not None)

    def recorded(self) -> list[TwistRecord]:
        with self.lock:
            return list(self.twists)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        self._sub.undeclare()
        self.session.close()


class FakeRos2Arm:
    """A fake ROS 2 arm: publishes JointState on ``<ns>/joint_states`` at ``hz``, records the
    PoseStamped on ``<ns>/target_pose`` and JointTrajectory on ``<ns>/joint_trajectory``."""

    NAMES = [f"panda_joint{i}" for i in range(1, 8)]

    def __init__(self, port: int, namespace: str = "/arm1", domain: int = 0, hz: float = 20.0):
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
        conf.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
        conf.insert_json5("scouting/multicast/enabled", "false")
        self.session = zenoh.open(conf)
        self.positions = [0.1, -0.5, 0.0, -2.0, 0.0, 1.5, 0.7]
        self.lock = threading.Lock()
        self.poses: list[tuple[int, int, object]] = []          # (rx_ns, attachment t_ns, msg)
        self.trajectories: list[tuple[int, int, object]] = []
        self._pub = self.session.declare_publisher(data_key(domain, namespace, "joint_states",
                                                            "sensor_msgs/msg/JointState"))
        self._subs = [
            self.session.declare_subscriber(data_key(domain, namespace, "target_pose", "geometry_msgs/msg/PoseStamped"),
                                            self._on(self.poses, "geometry_msgs/msg/PoseStamped")),
            self.session.declare_subscriber(
                data_key(domain, namespace, "joint_trajectory", "trajectory_msgs/msg/JointTrajectory"),
                self._on(self.trajectories, "trajectory_msgs/msg/JointTrajectory"))]
        self.hz = hz
        self._seq = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _on(self, into: list, ros_type: str):
        def cb(s: zenoh.Sample) -> None:
            _seq, t_ns, _n, _gid = unpack_attachment(s.attachment.to_bytes())
            m = TYPES.deserialize_cdr(s.payload.to_bytes(), ros_type)
            with self.lock:
                into.append((time.time_ns(), t_ns, m))
        return cb

    def _run(self) -> None:
        import numpy as np
        T = TYPES.types
        while not self._stop.wait(1.0 / self.hz):
            t = time.time_ns()
            m = T["sensor_msgs/msg/JointState"](
                header=T["std_msgs/msg/Header"](stamp=_stamp(t), frame_id=""), name=self.NAMES,
                position=np.asarray(self.positions, np.float64), velocity=np.zeros(0), effort=np.zeros(0))
            self._seq += 1
            self._pub.put(bytes(TYPES.serialize_cdr(m, "sensor_msgs/msg/JointState")),
                          attachment=pack_attachment(self._seq, t, bytes(16)))

    def recorded(self):
        with self.lock:
            return list(self.poses), list(self.trajectories)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        for sub in self._subs:
            sub.undeclare()
        self.session.close()
