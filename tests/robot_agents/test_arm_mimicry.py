"""MM human_arm (seed 001 §II joint mimicry): a person's arm angles onto the Panda's joints 1, 2, 4, 6,
and their desired speeds and accelerations as the trajectory the joint controller follows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_agents.arm import ArmCore, ArmParams, human_arm_rates, human_arm_targets
from tests.robot_agents.arm_helpers import T0, named, send

HOME = (0.0, -0.6, 0.0, -2.4, 0.0, 1.8, 0.785)  # table.yaml
MAPPED = [0, 1, 3, 5]


def test_the_angles_set_joints_1_2_4_6_about_home():
    # Tn → joint 1, −j1 → joint 2, j2 − π → joint 4, π + 1.8 − j3 → joint 6; joints 3, 5, 7 stay home
    assert human_arm_targets([0.5, 0.6, math.pi - 0.7, math.pi - 0.2], HOME) == pytest.approx(
        [0.5, -0.6, 0.0, -0.7, 0.0, 2.0, 0.785])
    assert human_arm_rates([0.1, 0.2, 0.3, 0.4]) == pytest.approx([0.1, -0.2, 0.0, 0.3, 0.0, -0.4, 0.0])


def test_human_arm_moves_the_mapped_joints_clips_at_the_limits_then_deadman_holds():
    arm = ArmCore("arm-mimic")
    arm.now_ns = T0
    try:
        angles = [0.5, 0.3, math.pi - 1.0, 0.5]  # the wrist bent far: joint 6 would be 4.44, past its 3.82 limit
        for _ in range(40):  # a person holding still, 20 frames a second for 2 s
            assert send(arm, "MM", "human_arm", angles=angles) == []
            arm.run(0.05)
        want = human_arm_targets(angles, HOME)
        assert want[5] == pytest.approx(math.pi + 1.3) and arm.sim.q_goal[5] == arm.sim.q_hi[5]
        assert arm.sim.joints() == pytest.approx(np.clip(want, arm.sim.q_lo, arm.sim.q_hi), abs=0.01)
        assert arm.mode == "mm" and arm.guard == "ok"
        events = arm.run(0.3 + 2 * arm.dt)  # the stream stops
        assert named(events, "deadman")
        q = arm.sim.q_cmd.copy()
        arm.run(0.5)
        assert np.array_equal(arm.sim.q_cmd, q)
    finally:
        arm.close()


def test_angles_out_of_range_are_refused_with_the_reason():
    arm = ArmCore("arm-mimic")
    arm.now_ns = T0
    try:
        [e] = send(arm, "MM", "human_arm", angles=[0.1, 0.2, 0.3, 4.0])
        assert e.event == "cmd_rejected" and "args.angles[3]: 4.0 out of range [0, 3.14159]" in e.detail
        [e] = send(arm, "MM", "human_arm", angles=[0.1, 0.2, 0.3, 0.4], rates=[0.0, math.inf, 0.0, 0.0])
        assert e.event == "cmd_rejected" and "args.rates[1]: expected a finite number" in e.detail
    finally:
        arm.close()


def flexion(t: float) -> tuple[float, float, float]:
    """j1 of a person swinging the upper arm: 0.6 ± 0.3 rad every 2 s, with its speed and acceleration."""
    w = math.pi
    return 0.6 + 0.3 * math.sin(w * t), 0.3 * w * math.cos(w * t), -0.3 * w * w * math.sin(w * t)


def follow_flexion(with_rates: bool) -> tuple[float, float]:
    """30 fps samples for 3 s into a sliding-mode arm: RMS error of the command and of joint 2 against
    the person's own −j1(t) at every physics step after the first second."""
    arm = ArmCore("arm-smc", params=ArmParams(arm_control="sliding-mode"))
    arm.now_ns = T0
    cmd_err, joint_err = [], []
    try:
        for k in range(90):
            q, qd, qdd = flexion(k / 30)
            args = {"angles": [0.5, q, math.pi - 0.7, math.pi]}
            if with_rates:
                args.update(rates=[0.0, qd, 0.0, 0.0], accelerations=[0.0, qdd, 0.0, 0.0])
            assert send(arm, "MM", "human_arm", **args) == []
            for i in range(1, 9):
                arm.run(arm.dt)
                if k >= 30:
                    truth = -flexion(k / 30 + i * arm.dt)[0]
                    cmd_err.append(arm.sim.q_cmd[1] - truth)
                    joint_err.append(arm.sim.joints()[1] - truth)
            if with_rates and k >= 30:  # the controller is given the person's speed (joint 2 = −j1)
                assert arm.sim.qd_cmd[1] == pytest.approx(-flexion(k / 30 + 8 * arm.dt)[1], abs=0.05)
        assert arm.guard == "ok"
        return float(np.sqrt(np.mean(np.square(cmd_err)))), float(np.sqrt(np.mean(np.square(joint_err))))
    finally:
        arm.close()


def test_rates_and_accelerations_feed_the_sliding_mode_controller():
    """With the person's speed and acceleration the desired trajectory between frames is theirs;
    without, the arm steps from frame to frame and lags (both measured in this run)."""
    cmd_with, joint_with = follow_flexion(with_rates=True)
    cmd_without, joint_without = follow_flexion(with_rates=False)
    assert cmd_with < 0.002 and joint_with < 0.01
    assert joint_without > 5 * joint_with
