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

    smc = SlidingModeControl(Unit(), SlidingModeGains(mu=2.0, k_s=3.0, k=4.0, boundary=0.5, tde=False))
    # e = 0.1, ė = 0.2 → s = 0.2 + 2·0.1 = 0.4 (eq. 15); q̈_r = 1 + 2·0.2 = 1.4
    # τ = 1.4 + 3·0.4 + 4·(0.4/0.5) = 5.8 (eq. 16, saturation inside the layer)
    tau = smc.torque(np.zeros(1), np.zeros(1), [0.1], [0.2], [1.0])
    assert tau == pytest.approx([5.8])
    # outside the layer the switching term saturates at k: s = 0.2 + 2·0.5 = 1.2, q̈_r = 0.4
    tau = smc.torque(np.zeros(1), np.zeros(1), [0.5], [0.2], [0.0])
    assert tau == pytest.approx([0.0 + 2 * 0.2 + 3.0 * 1.2 + 4.0])


def test_model_error_estimate_by_hand():
    """Time-delay estimation: the acceleration the last torque gave beyond the model's is
    subtracted from the next step's law."""
    class Unit:  # M̂ = I, no bias
        def mass_matrix(self, q):
            return np.eye(len(q))

        def bias(self, q, qd):
            return np.zeros(len(q))

    dt, d = 0.01, -3.0   # the plant: q̈ = τ + d (an unmodelled load), unit inertia
    smc = SlidingModeControl(Unit(), SlidingModeGains(mu=2.0, k_s=3.0, k=4.0, boundary=0.5), dt=dt)
    tau1 = smc.torque(np.zeros(1), np.zeros(1), [0.1], [0.2], [1.0])
    assert tau1 == pytest.approx([5.8]) and smc.model_error is None      # nothing to estimate yet
    qd2 = (tau1 + d) * dt                                                # what the step really did
    tau2 = smc.torque(np.zeros(1), qd2, [0.1], [0.2], [1.0])
    assert smc.model_error == pytest.approx([d])
    s = 0.2 - qd2[0] + 2 * 0.1
    law = 1.0 + 2 * (0.2 - qd2[0]) + 3 * s + 4 * s / 0.5
    assert tau2 == pytest.approx([law - d])                              # the load cancelled
    off = SlidingModeControl(Unit(), SlidingModeGains(mu=2.0, k_s=3.0, k=4.0, boundary=0.5, tde=False), dt=dt)
    off.torque(np.zeros(1), np.zeros(1), [0.1], [0.2], [1.0])
    assert off.torque(np.zeros(1), qd2, [0.1], [0.2], [1.0]) == pytest.approx([law])


@pytest.mark.parametrize("trajectory", ["reach", "sine"])
def test_smc_no_worse_nominally_and_better_under_payload_and_mismatch(trajectory):
    """Seed 001's claim for SMC, on the bench's trajectories: no worse than the position
    motors with an exact model, better with a 1 kg payload or 20 % more inertia than modelled."""
    for case in ("nominal", "payload_1kg", "inertia_+20%"):
        smc = run("sliding-mode", case, trajectory)
        pos = run("position", case, trajectory)
        assert smc["rms_error_rad"] <= pos["rms_error_rad"], case


def test_without_the_model_error_estimate_a_payload_wins_over_eq16():
    """What the estimate buys (so removing it fails a test): eq. 16 alone falls behind the
    position motors under the payload."""
    alone = run("sliding-mode", "payload_1kg", "reach", SlidingModeGains(tde=False))
    smc = run("sliding-mode", "payload_1kg", "reach")
    assert alone["rms_error_rad"] > run("position", "payload_1kg", "reach")["rms_error_rad"]
    assert smc["rms_error_rad"] < alone["rms_error_rad"] / 3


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
