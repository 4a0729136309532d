"""The arm's ROS 2 backend against a fake ROS 2 arm over real Zenoh: MM ee becomes a
PoseStamped target, SP home a JointTrajectory, the deadman a hold at the measured joints,
and a target outside the workspace is refused before anything is sent."""

from __future__ import annotations

import subprocess
import sys

import pytest

from protocol.messages import RobotCommand, decode
from robot_agents.arm_ros2 import PANDA_HOME
from robot_agents.base import DEFAULT_DEADMAN_MS
from tests.conftest import ROOT, free_port, wait_for
from tests.robot_agents.fake_ros2_robot import FakeRos2Arm
from tests.robot_agents.zenoh_helpers import KEYS, status

STEP_MS, MARGIN_MS = 20.0, 150.0


def send(port: int, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sleevelink.cli", "send", "arm1", *args, "--mode", "peer",
                           "--connect", f"tcp/127.0.0.1:{port}"], cwd=ROOT, capture_output=True, text=True,
                          timeout=60)


def test_arm_targets_home_and_hold_over_ros2(procs):
    port = free_port()
    procs.sleevelink("robot", "arm", "--backend", "ros2", "--id", "arm1", "--ros-namespace", "/arm1",
                     "--listen", f"tcp/127.0.0.1:{port}", "--log-level", "WARNING")
    arm = FakeRos2Arm(port)
    cmds: list[RobotCommand] = []
    sub = arm.session.declare_subscriber(KEYS.robot_cmd("arm1"),
                                         lambda s: cmds.append(decode(s.payload.to_bytes(), RobotCommand)))
    try:
        wait_for(lambda: status(arm.session, "arm1").get("joint_states", 0) > 0, timeout=30, what="joint states")
        r = send(port, "MM", "ee", "--position", "0.5,0.1,0.3", "--repeat-hz", "20", "--for", "1")
        assert r.returncode == 0, r.stderr
        last = cmds[-1].t_ns
        wait_for(lambda: arm.recorded()[1], timeout=10, what="a hold trajectory")
        poses, trajs = arm.recorded()
        assert len(poses) >= 10
        p = poses[-1][2]
        assert (p.pose.position.x, p.pose.position.y, p.pose.position.z) == pytest.approx((0.5, 0.1, 0.3))
        assert (p.pose.orientation.x, p.pose.orientation.w) == (1.0, 0.0) and p.header.frame_id == "base_link"
        hold_t, hold = trajs[0][1], trajs[0][2]
        assert list(hold.joint_names) == FakeRos2Arm.NAMES
        assert list(hold.points[0].positions) == pytest.approx(arm.positions)
        after_ms = (hold_t - last) / 1e6
        print(f"hold {after_ms:.1f} ms after the last command")
        assert DEFAULT_DEADMAN_MS - STEP_MS <= after_ms <= DEFAULT_DEADMAN_MS + STEP_MS + MARGIN_MS

        n_poses = len(poses)
        r = send(port, "MM", "ee", "--position", "2.0,0,0.3")
        assert r.returncode == 0, r.stderr
        r = send(port, "SP", "home")
        assert r.returncode == 0, r.stderr
        wait_for(lambda: len(arm.recorded()[1]) >= 2, timeout=10, what="the home trajectory")
        poses, trajs = arm.recorded()
        home = trajs[-1][2]
        assert list(home.points[0].positions) == pytest.approx(PANDA_HOME)
        assert home.points[0].time_from_start.sec == 3
        assert len(poses) == n_poses, "a target outside the workspace is never sent"
        assert status(arm.session, "arm1")["counters"]["rejected"] == 1
    finally:
        sub.undeclare()
        arm.close()


def test_core_holds_once_per_stop_and_refuses_what_does_not_map():
    from protocol.messages import Estop
    from robot_agents.arm_ros2 import Ros2ArmCore
    core = Ros2ArmCore("a")
    core.joint_state(FakeRos2Arm.NAMES, [0.0] * 7, 1)
    core.handle(RobotCommand(seq=1, t_ns=10, ctype="MM", name="ee", args={"position": [0.5, 0, 0.3]}, source="t"), 10)
    assert core.outputs() == [("pose", (0.5, 0.0, 0.3))]
    core.estop(Estop(engaged=True), 20)
    for t in range(30, 200, 20):
        core.control_step(t)
    assert [k for k, _ in core.outputs()] == ["trajectory"], "one hold, not one per step"
    events = core.handle(RobotCommand(seq=2, t_ns=300, ctype="MM", name="gripper", args={"closure": 1.0},
                                      source="t"), 300)
    assert core.gate.counters.estop_blocked == 1 and not events
    core.estop(Estop(engaged=False), 310)
    events = core.handle(RobotCommand(seq=3, t_ns=320, ctype="MM", name="gripper", args={"closure": 1.0},
                                      source="t"), 320)
    assert events[0].event == "cmd_rejected" and "takes no MM gripper command" in events[0].detail


def test_ros2_flags_are_typed_params_and_a_bad_one_is_named(capsys):
    """Both ROS 2 cores take their flags as a typed Params dataclass, as the PyBullet cores do."""
    from robot_agents.arm_ros2 import Ros2ArmCore
    from robot_agents.params import params_from_args
    from robot_agents.ros2_shell import build_parser, run
    from robot_agents.rover_ros2 import Ros2RoverCore

    base = ["--id", "r1", "--ros-namespace", "/r1"]
    args = build_parser("rover").parse_args([*base, "--max-linear", "0.3", "--scan-timeout-ms", "200"])
    rover = Ros2RoverCore("r1", None, params_from_args(Ros2RoverCore.Params, args))
    assert (rover.max_linear, rover.scan_timeout_ns, rover.params.deadman_ms) == (0.3, 200_000_000, DEFAULT_DEADMAN_MS)
    args = build_parser("arm").parse_args([*base, "--workspace", "0.1,-0.4,0,0.7,0.4,0.9", "--home-s", "2"])
    arm = Ros2ArmCore("a", None, params_from_args(Ros2ArmCore.Params, args))
    assert arm.lo.tolist() == [0.1, -0.4, 0.0] and arm.hi.tolist() == [0.7, 0.4, 0.9] and arm.home_s == 2.0
    assert Ros2ArmCore("a").home == PANDA_HOME
    for kind, flag, value, problem in (("rover", "--max-linear", "9", "--max-linear: 9 must be in (0, 5]"),
                                       ("rover", "--deadman-ms", "0", "--deadman-ms: 0 must be in (0, 600000]"),
                                       ("arm", "--workspace", "0.8,0,0,0.2,1,1", "each minimum must be below"),
                                       ("arm", "--home", "0,x", "--home '0,x': expected comma-separated numbers")):
        assert run(kind, [*base, flag, value]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and problem in err and err.startswith(f"sleevelink robot {kind}: ")
