"""Sliding-mode arm control (seed 001 eqs. 13-19) against PyBullet's position motors.

Errors are in simulated time on a fixed 240 Hz step: deterministic, so ratios are asserted."""

import numpy as np
import pytest

from robot_agents.arm import ArmCore, ArmParams
from robot_agents.arm_control import SlidingModeControl, SlidingModeGains
from robot_agents.arm_control_bench import run


def test_sliding_surface_and_law_by_hand():
    class Unit:  # M̂ = I, no bias: τ = q̈_r + k_s s + k sat(s/φ)
        def mass_matrix(self, q):
            return np.eye(len(q))

        def bias(self, q, qd):
            return np.zeros(len(q))

    smc = SlidingModeControl(Unit(), SlidingModeGains(mu=2.0, k_s=3.0, k=4.0, boundary=0.5))
    # e = 0.1, ė = 0.2 → s = 0.2 + 2·0.1 = 0.4 (eq. 15); q̈_r = 1 + 2·0.2 = 1.4
    # τ = 1.4 + 3·0.4 + 4·(0.4/0.5) = 5.8 (eq. 16, saturation inside the layer)
    tau = smc.torque(np.zeros(1), np.zeros(1), [0.1], [0.2], [1.0])
    assert tau == pytest.approx([5.8])
    # outside the layer the switching term saturates at k: s = 0.2 + 2·0.5 = 1.2, q̈_r = 0.4
    tau = smc.torque(np.zeros(1), np.zeros(1), [0.5], [0.2], [0.0])
    assert tau == pytest.approx([0.0 + 2 * 0.2 + 3.0 * 1.2 + 4.0])


def test_smc_no_worse_than_position_control_nominal():
    smc = run("sliding-mode", "nominal", "reach")
    pos = run("position", "nominal", "reach")
    assert smc["rms_error_rad"] <= pos["rms_error_rad"]


def test_boundary_layer_keeps_chattering_down():
    with_layer = run("sliding-mode", "nominal", "reach")
    sign_only = run("sliding-mode", "nominal", "reach", SlidingModeGains(boundary=0.0))
    bound = 0.05  # N m mean |Δτ| per step; the position motors give ~0.01 on this reach
    assert with_layer["chattering_nm"] < bound
    assert sign_only["chattering_nm"] > bound  # so the bound does catch a sgn(s) law


def test_arm_selects_sliding_mode_and_holds_home():
    core = ArmCore("arm1", params=ArmParams(arm_control="sliding-mode"))
    try:
        home = core.sim.joints().copy()
        for _ in range(240):
            core.sim.step()
        assert core.status_fields()["arm_control"] == "sliding-mode"
        assert np.max(np.abs(core.sim.joints() - home)) < 0.01
    finally:
        core.close()
