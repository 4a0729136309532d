"""Seed 004's descriptors, mapping and stabilisation, to the value."""

import math

import numpy as np
import pytest

from hand_tracking.landmarks import HandPose, hand_landmarks
from hand_tracking.servo import HOME_DEG, ServoConfig, ServoMapper, descriptors


def flat_hand() -> np.ndarray:
    """21 landmarks placed by hand so every descriptor can be computed on paper."""
    lm = np.zeros((21, 3))
    lm[0] = (0.50, 0.60, 0.0)    # wrist
    lm[5] = (0.45, 0.50, 0.0)    # index MCP
    lm[9] = (0.50, 0.48, -0.05)  # middle MCP: 0.12 up, 0.05 toward the camera
    lm[13] = (0.55, 0.50, 0.0)
    lm[17] = (0.60, 0.52, 0.0)   # pinky MCP
    lm[4] = (0.40, 0.40, 0.0)    # thumb tip
    lm[8] = (0.43, 0.36, 0.0)    # index tip
    return lm


def test_five_descriptors_against_hand_computed_values():
    d = descriptors(flat_hand())
    assert d.palm_x == pytest.approx((0.50 + 0.45 + 0.50 + 0.55 + 0.60) / 5)
    assert d.palm_y == pytest.approx((0.60 + 0.50 + 0.48 + 0.50 + 0.52) / 5)
    assert d.size == pytest.approx(0.12)                                        # |(0, -0.12)|
    assert d.rotation_deg == pytest.approx(math.degrees(math.atan2(0.02, 0.15)))  # index -> pinky MCP
    assert d.pitch_deg == pytest.approx(math.degrees(math.atan2(0.05, 0.12)))     # toward the camera
    assert d.pinch == pytest.approx(0.05 / 0.12)                                # |(0.03, -0.04)| / size
    with pytest.raises(ValueError, match="21 finite landmarks"):
        descriptors(np.zeros((20, 3)))


def test_simulated_hand_moves_each_descriptor_alone():
    base = descriptors(hand_landmarks(HandPose()))
    moved = descriptors(hand_landmarks(HandPose(palm_x=0.6, rotation_deg=15.0)))
    assert moved.palm_x - base.palm_x == pytest.approx(0.1) and moved.palm_y == pytest.approx(base.palm_y)
    assert moved.rotation_deg - base.rotation_deg == pytest.approx(15.0)
    assert descriptors(hand_landmarks(HandPose(pitch_deg=25.0))).pitch_deg == pytest.approx(25.0)
    assert descriptors(hand_landmarks(HandPose(pinch=True))).pinch < 0.1 < 1.0 < base.pinch


def at(palm_x: float, pinch: bool = False) -> np.ndarray:
    return hand_landmarks(HandPose(palm_x=palm_x, pinch=pinch))


def test_three_sample_mean_and_two_degree_threshold():
    m = ServoMapper()
    assert m.step(0.0, at(0.5)) is None                 # the reference pose: everything at home
    x120 = 0.5 + 30 / 150                               # palm 0.2 image widths right: servo 0 -> 120
    assert m.step(1 / 30, at(x120))[0] == pytest.approx(105.0)   # mean(90, 120)
    assert m.step(2 / 30, at(x120))[0] == pytest.approx(110.0)   # mean(90, 120, 120)
    assert m.step(3 / 30, at(x120))[0] == pytest.approx(120.0)   # mean(120, 120, 120)
    assert m.step(4 / 30, at(x120 + 1.5 / 150)) is None          # filtered 120.5: under 2 degrees
    out = m.step(5 / 30, at(x120 + 6 / 150))                     # mean(120, 121.5, 126) = 122.5
    assert out[0] == pytest.approx(122.5) and list(out[1:]) == pytest.approx(HOME_DEG[1:], abs=1e-9)


def test_rate_limit_of_30_ms_on_frame_times():
    m = ServoMapper()
    m.step(0.0, at(0.5))
    sent = [t for t in np.arange(1, 12) * 0.01 if m.step(float(t), at(0.5 + 0.05 * t / 0.01)) is not None]
    assert sent == pytest.approx([0.01, 0.04, 0.07, 0.10])      # one command per >= 0.03 s


def test_clamps_servo_range_and_gripper():
    m = ServoMapper(ServoConfig(gripper_closed_deg=170.0))
    m.step(0.0, at(0.5))
    for k in range(1, 5):
        m.step(k * 0.04, at(0.5 + 0.9, pinch=True))            # 135 degrees right of the reference
    assert m.applied[0] == 180.0 and m.applied[5] == 140.0     # [0, 180]; the gripper [0, 140]


def test_pinch_toggles_the_gripper_with_hysteresis_and_hold_mode_follows_it():
    m, t = ServoMapper(), 0.0
    seq = [False, True, True, False, False, True, False]       # pinch, release, pinch again
    grip = []
    for pinched in seq:
        out = m.step(t, at(0.5, pinch=pinched))
        grip.append(m.applied[5] if out is None else out[5])
        t += 0.04
    assert grip == [0.0, 140.0, 140.0, 140.0, 140.0, 0.0, 0.0]  # closes on the first pinch, opens on the next
    m, t, grip = ServoMapper(ServoConfig(pinch_mode="hold")), 0.0, []
    for pinched in seq:
        m.step(t, at(0.5, pinch=pinched))
        grip.append(m.applied[5])
        t += 0.04
    assert grip == [0.0, 140.0, 140.0, 0.0, 0.0, 140.0, 0.0]


def test_lost_hand_returns_home_gradually():
    m = ServoMapper()
    m.step(0.0, at(0.5))
    for k in range(1, 4):
        m.step(k * 0.04, at(0.5 + 30 / 150, pinch=(k == 1)))   # servo 0 at 120, gripper closed
    assert m.applied[0] == pytest.approx(120.0) and m.applied[5] == 140.0
    assert m.step(0.3, None) is None                            # lost, but not yet for 0.5 s
    out = m.step(0.62, None)                                    # lost 0.5 s: one 2-degree step home
    assert out[0] == pytest.approx(118.0) and out[5] == 0.0
    t, last = 0.62, out
    while (o := m.step(t := t + 0.03, None)) is not None:
        assert abs(o[0] - last[0]) <= 2.0 + 1e-9
        last = o
    assert list(m.applied) == pytest.approx(HOME_DEG)
