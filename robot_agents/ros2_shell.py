"""`sleevelink robot rover|arm --backend ros2 --id ID --ros-namespace /NS [--ros-domain 0]`.

The same agent as robot_agents/shell.py (sleevelink keys in, state / events /
status out, the command gate, deadman and e-stop in the core), with a real
robot behind it over ROS 2 instead of a PyBullet world: the agent is a ROS 2
node ``sleevelink_<id>`` in the namespace on rmw_zenoh (ros2.py), on the
agent's own Zenoh session. For the rover it

- subscribes to ``scan`` (sensor_msgs/LaserScan) and ``odom`` (nav_msgs/Odometry),
- publishes ``cmd_vel`` (geometry_msgs/Twist) after every control step while
  the rover moves (``--control-hz``, default 50), and at once after a command
  or an e-stop changes it;

and for the arm (arm_ros2.py) subscribes to ``joint_states`` and publishes
``target_pose`` (geometry_msgs/PoseStamped) and ``joint_trajectory``
(trajectory_msgs/JointTrajectory: home, and a hold when it must stop).

Point the session at the robot's Zenoh router (``--mode client|peer --connect
tcp/ROBOT:7447``; rmw_zenoh's router listens on 7447). The ROS domain defaults
to ``$ROS_DOMAIN_ID`` (else 0), as in ROS 2.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from runtime.service import open_agent, service_parser

from .arm_ros2 import GRIPPER_DOWN
from .params import add_params, params_from_args
from .registry import kinds
from .ros2 import DEFAULT_DISTRO, DISTROS, RosError, RosNode, stamp_ns, yaw_of
from .shell import RobotShell

# robot kind -> its ROS 2 core (module:Class) and the shell that wires its topics
ROS2_KINDS: dict[str, str] = {"rover": "robot_agents.rover_ros2:Ros2RoverCore",
                              "arm": "robot_agents.arm_ros2:Ros2ArmCore"}


# robot kind -> its topic flags and default names
TOPICS = {"rover": (("--scan-topic", "scan"), ("--odom-topic", "odom"), ("--cmd-vel-topic", "cmd_vel"),
                    ("--cliff-front-topic", ""), ("--cliff-back-topic", "")),
          "arm": (("--joint-states-topic", "joint_states"), ("--target-pose-topic", "target_pose"),
                  ("--trajectory-topic", "joint_trajectory"))}


def core_class(kind: str):
    import importlib
    module, name = ROS2_KINDS[kind].split(":")
    return getattr(importlib.import_module(module), name)


def _env_domain() -> int:
    text = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return 0
    try:
        return int(text)
    except ValueError:
        raise SystemExit(f"sleevelink robot: ROS_DOMAIN_ID={text!r} is not a number") from None


def build_parser(kind: str) -> argparse.ArgumentParser:
    cls = core_class(kind)
    p = service_parser(f"sleevelink robot {kind} --backend ros2",
                       f"run a {kind} robot agent for a real robot over ROS 2 (rmw_zenoh)")
    p.add_argument("--backend", choices=("ros2",), default="ros2")
    p.set_defaults(physics_nice=0)  # no physics here: the loop talks to the real robot, at full priority
    p.add_argument("--ros-namespace", required=True, metavar="/NS", help="the robot's ROS 2 namespace")
    p.add_argument("--ros-domain", type=int, default=_env_domain(),
                   help="ROS_DOMAIN_ID (default $ROS_DOMAIN_ID or 0)")
    p.add_argument("--ros-distro", choices=tuple(DISTROS), default=DEFAULT_DISTRO,
                   help=f"the robot's ROS 2 distribution: its message type hashes (default {DEFAULT_DISTRO})")
    p.add_argument("--node-name", help="ROS 2 node name (default sleevelink_<id>)")
    g = p.add_argument_group("topics (relative names resolve in --ros-namespace)")
    for flag, default in TOPICS[kind]:
        g.add_argument(flag, default=default)
    p.add_argument("--base-frame", default="base_link", help="frame_id of the arm's pose targets")
    p.add_argument("--control-hz", type=float, default=50.0, help="control steps per second (default 50)")
    p.add_argument("--state-hz", type=float, default=30.0, metavar="H", help="state publish rate (>= 20)")
    p.set_defaults(realtime_factor=1.0, world="")
    add_params(p, cls.Params, f"{kind} (ROS 2)")
    return p


class Ros2RoverShell(RobotShell):
    """RobotShell's command, e-stop and state handling, with ROS 2 topics for the world."""

    def __init__(self, agent, core, args):
        super().__init__(agent, core, args)
        self.node = RosNode(agent.session, args.node_name or f"sleevelink_{core.id}", args.ros_namespace,
                            args.ros_domain, args.ros_distro, subscribe_raw=agent.subscribe_raw)
        self.cmd_vel = self.node.publisher(args.cmd_vel_topic, "geometry_msgs/msg/Twist")
        self.node.subscribe(args.scan_topic, "sensor_msgs/msg/LaserScan", self.on_scan)
        self.node.subscribe(args.odom_topic, "nav_msgs/msg/Odometry", self.on_odom)
        for side, topic in (("front", args.cliff_front_topic), ("back", args.cliff_back_topic)):
            if topic:  # sensor_msgs/Range looking down at the edge: the ledge guard
                self.node.subscribe(topic, "sensor_msgs/msg/Range", self._on_cliff(side))
        self.last_scan_stamp_ns = 0
        self._vec = self.node.types.types["geometry_msgs/msg/Vector3"]
        self._twist = self.node.types.types["geometry_msgs/msg/Twist"]

    def on_scan(self, m, _t_ns: int, _sample) -> None:
        self.last_scan_stamp_ns = stamp_ns(m.header)
        self.core.scan(m.ranges, m.angle_min, m.angle_increment, m.range_min, m.range_max, time.time_ns())

    def _on_cliff(self, side: str):
        def on_range(m, _t_ns: int, _sample) -> None:
            self.core.cliff(side, m.range, time.time_ns())
        return on_range

    def on_odom(self, m, _t_ns: int, _sample) -> None:
        p, t = m.pose.pose, m.twist.twist
        self.core.odometry(p.position.x, p.position.y, yaw_of(p.orientation), t.linear.x, t.angular.z,
                           time.time_ns())

    def publish_events(self, events) -> None:
        super().publish_events(events)
        now = time.time_ns()
        out = self.core.cmd_vel(now)
        if out is not None:
            v, w = out
            self.cmd_vel.put(self._twist(linear=self._vec(x=v, y=0.0, z=0.0),
                                         angular=self._vec(x=0.0, y=0.0, z=w)), now)

    def status(self) -> dict:
        return {**self.core.status(), "backend": "ros2", "ros_node": self.node.node_token,
                "ros_topics": {"cmd_vel": self.cmd_vel.topic.key},
                "cmd_vel_sent": self.cmd_vel.seq,
                "control_hz_achieved": round(self.loop.achieved_factor() / self.core.dt, 1)}


class Ros2ArmShell(RobotShell):
    """joint_states in; target_pose (PoseStamped) and joint_trajectory (JointTrajectory) out."""

    def __init__(self, agent, core, args):
        super().__init__(agent, core, args)
        self.node = RosNode(agent.session, args.node_name or f"sleevelink_{core.id}", args.ros_namespace,
                            args.ros_domain, args.ros_distro, subscribe_raw=agent.subscribe_raw)
        self.pose_pub = self.node.publisher(args.target_pose_topic, "geometry_msgs/msg/PoseStamped")
        self.traj_pub = self.node.publisher(args.trajectory_topic, "trajectory_msgs/msg/JointTrajectory")
        self.node.subscribe(args.joint_states_topic, "sensor_msgs/msg/JointState", self.on_joints)
        self.frame = args.base_frame
        self.T = self.node.types.types

    def on_joints(self, m, _t_ns: int, _sample) -> None:
        self.core.joint_state(m.name, m.position, time.time_ns())

    def _header(self, now: int):
        T = self.T
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
            sec=now // 1_000_000_000, nanosec=now % 1_000_000_000), frame_id=self.frame)

    def publish_events(self, events) -> None:
        super().publish_events(events)
        T, now = self.T, time.time_ns()
        for kind, data in self.core.outputs():
            if kind == "pose":
                x, y, z = data
                qx, qy, qz, qw = GRIPPER_DOWN
                self.pose_pub.put(T["geometry_msgs/msg/PoseStamped"](
                    header=self._header(now), pose=T["geometry_msgs/msg/Pose"](
                        position=T["geometry_msgs/msg/Point"](x=x, y=y, z=z),
                        orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw))), now)
            else:
                names, positions, seconds = data
                dur = T["builtin_interfaces/msg/Duration"](sec=int(seconds), nanosec=int((seconds % 1) * 1e9))
                point = T["trajectory_msgs/msg/JointTrajectoryPoint"](
                    positions=np.asarray(positions, np.float64), velocities=np.zeros(0), accelerations=np.zeros(0),
                    effort=np.zeros(0), time_from_start=dur)
                self.traj_pub.put(T["trajectory_msgs/msg/JointTrajectory"](
                    header=self._header(now), joint_names=list(names), points=[point]), now)

    def status(self) -> dict:
        return {**self.core.status(), "backend": "ros2", "ros_node": self.node.node_token,
                "ros_topics": {"target_pose": self.pose_pub.topic.key, "joint_trajectory": self.traj_pub.topic.key},
                "poses_sent": self.pose_pub.seq, "trajectories_sent": self.traj_pub.seq}


SHELLS = {"rover": Ros2RoverShell, "arm": Ros2ArmShell}


def run(kind: str, argv: list[str]) -> int:
    if kind not in ROS2_KINDS:
        print(f"sleevelink robot {kind}: no ROS 2 backend for {kind} yet "
              f"(ROS 2 kinds: {', '.join(ROS2_KINDS)}; PyBullet kinds: {', '.join(kinds())})", file=sys.stderr)
        return 2
    args = build_parser(kind).parse_args(argv)
    if not 1.0 <= args.control_hz <= 1000.0:
        print(f"sleevelink robot {kind}: --control-hz {args.control_hz}: must be in [1, 1000]", file=sys.stderr)
        return 2
    cls = core_class(kind)
    try:
        core = cls(args.id, None, params_from_args(cls.Params, args))   # ValueError names the flag
        core.dt = 1.0 / args.control_hz
        agent = open_agent("robot", args)
        try:
            shell = SHELLS[kind](agent, core, args)
        except Exception:
            agent.close()
            raise
    except (ValueError, RosError) as e:
        print(f"sleevelink robot {kind}: {e}", file=sys.stderr)
        return 2
    shell.start()
    return agent.run_forever()
