"""The rover's ROS 2 backend against a fake ROS 2 robot over real Zenoh (rmw_zenoh's wire).

Three OS processes: the rover agent (`sleevelink robot rover --backend ros2`),
`sleevelink send` repeating a VJ drive at 20 Hz, and this test's fake robot
(tests/robot_agents/fake_ros2_robot.py, written from rmw_zenoh's design
document with its own key and attachment code) publishing LaserScan and
Odometry and recording the Twists.
"""

from __future__ import annotations

import subprocess
import sys

import pytest
import xxhash

from protocol.messages import RobotCommand, decode
from robot_agents.base import DEFAULT_DEADMAN_MS
from tests.conftest import ROOT, free_port, wait_for
from tests.robot_agents.fake_ros2_robot import TYPES, FakeRos2Robot, data_key
from tests.robot_agents.zenoh_helpers import KEYS, status

CONTROL_HZ = 50.0
STEP_MS = 1000.0 / CONTROL_HZ
# scheduling slack between two processes on a shared machine (the bar itself is deadman + one step)
MARGIN_MS = 150.0


def send(port: int, *args: str) -> subprocess.CompletedProcess:
    argv = [sys.executable, "-m", "sleevelink.cli", "send", "rover1", *args,
            "--mode", "peer", "--connect", f"tcp/127.0.0.1:{port}"]
    return subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=60)


@pytest.fixture
def rig(procs):
    port = free_port()
    procs.sleevelink("robot", "rover", "--backend", "ros2", "--id", "rover1", "--ros-namespace", "/rover1",
                     "--ros-domain", "0", "--control-hz", str(CONTROL_HZ), "--listen", f"tcp/127.0.0.1:{port}",
                     "--log-level", "WARNING")
    robot = FakeRos2Robot(port, "/rover1", wall_m=0.3)
    cmds: list[RobotCommand] = []
    sub = robot.session.declare_subscriber(KEYS.robot_cmd("rover1"),
                                           lambda s: cmds.append(decode(s.payload.to_bytes(), RobotCommand)))
    try:
        wait_for(lambda: status(robot.session, "rover1").get("scans", 0) > 0, timeout=30, what="scans reach the agent")
        yield port, robot, cmds
    finally:
        sub.undeclare()
        robot.close()


def between(twists, t0: int, t1: int):
    return [t for t in twists if t0 <= t.t_ns <= t1]


def test_guard_holds_through_ros2_and_deadman_sends_a_zero_twist(rig):
    port, robot, cmds = rig

    # a wall 0.3 m ahead: the guard holds the rover still while the operator drives
    r = send(port, "VJ", "drive", "--linear", "0.5", "--angular", "0", "--repeat-hz", "20", "--for", "1.5")
    assert r.returncode == 0, r.stderr
    blocked = between(robot.recorded(), cmds[0].t_ns, cmds[-1].t_ns)
    assert len(blocked) >= 20, f"only {len(blocked)} twists while 30 commands were sent"
    assert all(t.linear_x == 0.0 for t in blocked), sorted({t.linear_x for t in blocked})
    st = status(robot.session, "rover1")
    assert st["guard_trips"] >= 1, st  # (the guard reads ok again once the deadman stopped the stream)

    # the wall at 5 m: the same command drives at 0.5 m/s
    robot.wall_m = 5.0
    wait_for(lambda: (status(robot.session, "rover1")["ir_front_m"] or 0) > 4, what="the agent sees 5 m")
    n0 = len(cmds)
    r = send(port, "VJ", "drive", "--linear", "0.5", "--angular", "0", "--repeat-hz", "20", "--for", "1.5")
    assert r.returncode == 0, r.stderr
    drive = cmds[n0:]
    last_cmd_ns = drive[-1].t_ns
    wait_for(lambda: any(t.t_ns > last_cmd_ns and t.linear_x == 0.0 for t in robot.recorded()),
             timeout=10, what="a zero twist after the last command")
    twists = robot.recorded()
    moving = between(twists, drive[0].t_ns, last_cmd_ns)
    assert max(t.linear_x for t in moving) == pytest.approx(0.5, abs=1e-9)
    steady = [t.linear_x for t in moving if t.t_ns > drive[0].t_ns + 500_000_000]  # past the ramp
    assert steady and all(v == pytest.approx(0.5, abs=1e-9) for v in steady), steady

    # sends stop: the deadman's zero twist comes within deadman + one control step
    first_zero = next(t for t in twists if t.t_ns > last_cmd_ns and t.linear_x == 0.0)
    after_ms = (first_zero.t_ns - last_cmd_ns) / 1e6
    print(f"zero twist {after_ms:.1f} ms after the last command (bar {DEFAULT_DEADMAN_MS} + {STEP_MS:.0f} ms)")
    assert after_ms <= DEFAULT_DEADMAN_MS + STEP_MS + MARGIN_MS, after_ms
    assert after_ms >= DEFAULT_DEADMAN_MS - STEP_MS, f"stopped {after_ms:.0f} ms after: before the deadman"
    assert not robot.bad, robot.bad


def test_twist_wire_is_rmw_zenoh_and_node_is_in_the_ros_graph(rig):
    port, robot, cmds = rig
    robot.wall_m = 5.0
    r = send(port, "VJ", "drive", "--linear", "0.3", "--angular", "0.2", "--repeat-hz", "20", "--for", "0.6")
    assert r.returncode == 0, r.stderr
    wait_for(lambda: len(robot.recorded()) > 5, what="twists")
    twists = robot.recorded()

    # the exact key rmw_zenoh uses, CDR that rosbags decodes, the 33-byte attachment
    want_key = "0/rover1/cmd_vel/geometry_msgs::msg::dds_::Twist_/" + TYPES.hash_rihs01("geometry_msgs/msg/Twist")
    assert robot.cmd_vel_key == want_key == data_key(0, "/rover1", "cmd_vel", "geometry_msgs/msg/Twist")
    assert all(t.key == want_key for t in twists)
    assert twists[0].payload[:4] == b"\x00\x01\x00\x00"  # CDR little-endian encapsulation header
    m = TYPES.deserialize_cdr(twists[-1].payload, "geometry_msgs/msg/Twist")
    assert (m.linear.x, m.angular.z) == (twists[-1].linear_x, twists[-1].angular_z)
    assert any(t.angular_z == pytest.approx(0.2) for t in twists)
    seqs = [t.seq for t in twists]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs))), "sequence numbers count up by one"
    assert all(t.gid_len == 16 for t in twists) and len({t.gid for t in twists}) == 1
    assert all(abs(t.rx_ns - t.t_ns) < 5e9 for t in twists), "source timestamps are ns since the epoch"

    # liveliness: the node, its publisher on cmd_vel and subscriptions on scan and odom
    tokens = robot.liveliness()
    mine = [t.split("/") for t in tokens if "sleevelink_rover1" in t]
    node = [p for p in mine if p[5] == "NN"]
    assert len(node) == 1 and node[0][6:] == ["%", "%rover1", "sleevelink_rover1"], tokens
    by_topic = {(p[5], p[9]): p for p in mine if p[5] in ("MP", "MS")}
    assert set(by_topic) == {("MP", "%rover1%cmd_vel"), ("MS", "%rover1%scan"), ("MS", "%rover1%odom")}, tokens
    pub = by_topic[("MP", "%rover1%cmd_vel")]
    assert pub[10:12] == want_key.split("/")[3:5] and pub[12] == "::,10:,:,:,,"
    assert pub[2] == node[0][2] and pub[3] == node[0][3] == node[0][4], "same session and node id"
    # the GID in the attachment is XXH3-128 of the publisher's token, as rmw_zenoh computes it
    h = xxhash.xxh3_128_intdigest("/".join(pub).encode())
    assert twists[0].gid == (h & (2**64 - 1)).to_bytes(8, "little") + (h >> 64).to_bytes(8, "little")


def test_design_doc_type_hash_matches_rosbags():
    # design.md's own example: std_msgs/String on chatter
    assert data_key(0, "/", "chatter", "std_msgs/msg/String") == (
        "0/chatter/std_msgs::msg::dds_::String_/"
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18")
