"""Rover core: start poses, peers mirrored as bodies, perception, state fields."""

from __future__ import annotations

import math

import pytest

from robot_agents.rover import RoverCore, _parse_start
from robot_agents.shell import build_core, build_parser
from tests.robot_agents.rover_helpers import hold_vj, rover


def test_two_rovers_start_at_their_own_poses_from_one_world():
    a = build_core("rover", build_parser("rover").parse_args(["--id", "rover1"]))
    b = build_core("rover", build_parser("rover").parse_args(["--id", "rover2"]))
    a.run(0.2)
    b.run(0.2)
    assert a.true_pos[:2] == pytest.approx((2.0, 2.0), abs=0.01) and a.true_pos[2] == pytest.approx(0.22, abs=0.01)
    assert b.true_pos[:2] == pytest.approx((3.21, 0.3), abs=0.01)
    assert math.degrees(b.true_rpy[2]) == pytest.approx(90.0, abs=0.5)
    assert isinstance(a, RoverCore) and a.state().pose[0] == pytest.approx(2.0, abs=0.01)


def test_start_flag_overrides_the_world():
    core = build_core("rover", build_parser("rover").parse_args(["--id", "rover1", "--start", "5,-2,45"]))
    assert core.true_pos[:2] == pytest.approx((5.0, -2.0), abs=0.01)
    assert math.degrees(core.odom.yaw) == pytest.approx(45.0)
    with pytest.raises(ValueError, match="--start '1,2': expected"):
        _parse_start("1,2")


def test_a_mirrored_peer_blocks_the_way_and_leaves_when_dropped():
    core = rover(start=((1.0, 0.5, 0.0), 0.0))
    core.set_peer("rover9", "rover", (2.0, 0.5, 0.06, 0.0, 0.0, math.pi / 2))
    core.set_peer("arm1", "arm", (0.0,) * 6)             # only rovers are mirrored
    assert sorted(core.peers) == ["rover9"]
    core.run(0.1)
    # its deck (0.36 m across, turned 90 deg) has its near side at x = 1.82; our front face is at 1.2
    assert core.reading.ir_front == pytest.approx(0.62, abs=0.02)
    seen = {o["id"]: o for o in core.perception(core.now_ns).objects}
    assert seen["peer:rover9"]["cls"] == "rover"
    core.drop_peer("rover9")
    core.run(0.1)
    assert core.peers == {} and core.reading.ir_front == 1.0


def test_perception_reports_what_the_range_fan_sees():
    core = rover()                                       # facing course_obstacle_1, 1.6 m ahead
    core.run(0.1)
    seen = {o["id"]: o for o in core.perception(core.now_ns).objects}
    obs = seen["course_obstacle_1"]
    assert obs["cls"] == "obstacle"
    assert obs["position"][0] == pytest.approx(2.6, abs=0.05)      # its near face
    assert obs["size"] == pytest.approx((0.4, 1.0, 0.5), abs=0.01)


def test_state_carries_odometry_truth_and_sensors():
    core = rover()
    hold_vj(core, 0.5, 1.0)
    st = core.state()
    assert st.kind == "rover" and st.mode == "vj" and st.guard == "ok"
    assert st.velocity[0] == pytest.approx(0.5, abs=0.02)
    assert st.extra["ir_front_m"] < 1.0 and st.extra["odom_error_m"] < 0.02
    assert st.pose[0] == pytest.approx(st.extra["true_pose"][0], abs=0.02)
    assert st.last_cmd_seq > 0 and st.applied_t_ns > 0
