"""Each equation against values computed by hand: seed 000 eqs. 1, 3-5, the ray-ground goal, FK."""

import math

import numpy as np
import pytest

from interpreter.geometry import choose_object, cosine_scores, direction, hand_position, ray_ground
from interpreter.speed import decision_speed, eq1_speed


def test_eq1_interpolates_inside_the_force_range():
    # rho = 2 is halfway between rho_min 1 and rho_max 3: halfway between 0.1 and 1.0 m/s
    assert eq1_speed(2.0, 1.0, 3.0, 0.1, 1.0) == pytest.approx(0.55)
    assert eq1_speed(1.5, 1.0, 3.0, 0.1, 1.0) == pytest.approx(0.325)
    assert eq1_speed(1.0, 1.0, 3.0, 0.1, 1.0) == pytest.approx(0.1)
    assert eq1_speed(3.0, 1.0, 3.0, 0.1, 1.0) == pytest.approx(1.0)


def test_eq1_clamps_below_and_above():
    assert eq1_speed(0.2, 1.0, 3.0, 0.1, 1.0) == 0.1   # rho < rho_min -> v_min
    assert eq1_speed(7.0, 1.0, 3.0, 0.1, 1.0) == 1.0   # rho > rho_max -> v_max
    with pytest.raises(ValueError, match="rho_max"):
        eq1_speed(1.0, 2.0, 2.0, 0.1, 1.0)


def test_speed_falls_back_to_rho_norm_without_a_calibrated_range():
    assert decision_speed(rho=9.0, rho_norm=0.25, rho_min=0.0, rho_max=0.0, v_min=0.2, v_max=1.0) == pytest.approx(0.4)
    assert decision_speed(rho=2.0, rho_norm=0.9, rho_min=1.0, rho_max=3.0, v_min=0.1, v_max=1.0) == pytest.approx(0.55)


def test_direction_follows_pitch_and_yaw():
    np.testing.assert_allclose(direction(0, 0), [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(direction(-45, 0), [math.sqrt(0.5), 0, -math.sqrt(0.5)], atol=1e-12)
    np.testing.assert_allclose(direction(0, 90), [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(direction(90, 30), [0, 0, 1], atol=1e-12)


def test_ray_meets_the_ground_where_hand_computed():
    shoulder = np.array([0.0, 0.0, 1.5])
    hit = ray_ground(shoulder, direction(-45, 0), 0.0, 15.0)
    np.testing.assert_allclose(hit.goal, [1.5, 0.0, 0.0], atol=1e-12)
    hit = ray_ground(shoulder, direction(-45, 90), 0.0, 15.0)
    np.testing.assert_allclose(hit.goal, [0.0, 1.5, 0.0], atol=1e-12)
    # pitch -30 from 1.4 m: 2.8 m along the ray, 2.8 cos 30 = 2.4249 m ahead; ground at z = 0.2
    hit = ray_ground(np.array([-2.0, 1.0, 1.4]), direction(-30, 0), 0.2, 15.0)
    np.testing.assert_allclose(hit.goal, [-2.0 + 2.4 * math.cos(math.radians(30)), 1.0, 0.2], atol=1e-12)


def test_ray_ground_rejections_say_why():
    shoulder = np.array([0.0, 0.0, 1.5])
    assert ray_ground(shoulder, direction(0, 0), 0.0, 15.0).goal is None            # level: never meets
    assert "does not point down" in ray_ground(shoulder, direction(20, 0), 0.0, 15.0).reason
    far = ray_ground(shoulder, direction(-5, 0), 0.0, 15.0)                         # 1.5 / sin 5 = 17.2 m
    assert far.goal is None and "17.2 m away, beyond 15 m" in far.reason
    assert ray_ground(shoulder, direction(-5, 0), 0.0, 18.0).goal is not None
    assert "not above the ground" in ray_ground(np.array([0, 0, -0.1]), direction(-45, 0), 0.0, 15.0).reason


def test_eq3_cosine_similarity_by_hand():
    x_h = np.array([0.0, 0.0, 0.0])
    u = direction(0, 0)
    objects = np.array([[2.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 3.0, 0.0], [-1.0, 0.0, 0.0]])
    np.testing.assert_allclose(cosine_scores(x_h, u, objects), [1.0, math.sqrt(0.5), 0.0, -1.0], atol=1e-12)


def test_eq4_eq5_choice_and_gamma_rejection():
    x_h = np.array([0.0, 0.0, 1.0])
    objects = np.array([[1.0, math.tan(math.radians(20)), 1.0],    # 20 deg off the ray
                        [1.0, -math.tan(math.radians(40)), 1.0]])  # 40 deg off
    j, f = choose_object(x_h, direction(0, 0), objects, gamma_deg=15)
    assert j is None and f == pytest.approx(math.cos(math.radians(20)))
    j, f = choose_object(x_h, direction(0, 0), objects, gamma_deg=25)
    assert j == 0 and f == pytest.approx(math.cos(math.radians(20)))
    assert choose_object(x_h, direction(0, 0), np.zeros((0, 3)), 15) == (None, -1.0)


def test_closely_spaced_objects_are_told_apart():
    # two objects 2 deg apart as seen from the shoulder; pointing 0.6 deg nearer one picks it
    x_h = np.zeros(3)
    a = direction(-30, 10.0) * 2.0
    b = direction(-30, 12.0) * 2.0
    objects = np.array([a, b])
    assert choose_object(x_h, direction(-30, 10.4), objects, 15)[0] == 0
    assert choose_object(x_h, direction(-30, 11.6), objects, 15)[0] == 1


def test_forward_kinematics_of_the_human_arm():
    # upper arm hanging down, forearm level forward: hand L below and L ahead of the shoulder
    np.testing.assert_allclose(hand_position((0, 0, 0), (0, -90, 0), 0.3), [0.3, 0.0, -0.3], atol=1e-12)
    # both links forward-left at yaw 90, forearm raised 30 deg; roll does not move the hand
    p = hand_position((45, 30, 90), (10, 0, 90), 0.5)
    np.testing.assert_allclose(p, [0.0, 0.5 + 0.5 * math.cos(math.radians(30)), 0.25], atol=1e-12)
