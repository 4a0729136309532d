"""Seed 002's FSM: the full transition table, progressive steps, fine motion, frames, cues."""

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from interpreter.config import ConfigError, FsmConfig, load_config
from interpreter.core import Interpreter
from interpreter.fsm import FsmTeleop, Mode, misalignment_deg, transition
from tests.interpreter.interp_stream import commands, feedback, run, seg, stream

ROLES = [f"G{i}" for i in range(1, 13)]
T, R, C, F = "translation", "rotation", "coarse", "fine"

# (state, motion, control) -> {roles: next (state, motion, control)}; roles not listed self-loop
TABLE = {
    ("Idle", T, F): {"G1 G2 G3 G4 G5 G6": ("FineTune", T, F), "G10": ("Idle", R, F), "G11": ("Idle", T, C)},
    ("Idle", T, C): {"G1 G2 G3 G4 G5 G6": ("Translate", T, C), "G10": ("Idle", R, C), "G11": ("Idle", T, F)},
    ("Idle", R, F): {"G1 G2 G3 G4 G7 G8": ("FineTune", R, F), "G10": ("Idle", T, F), "G11": ("Idle", R, C)},
    ("Idle", R, C): {"G1 G2 G3 G4 G7 G8": ("Rotate", R, C), "G10": ("Idle", T, C), "G11": ("Idle", R, F)},
    ("Translate", T, C): {"G9": ("Idle", T, C)},
    ("Rotate", R, C): {"G9": ("Idle", R, C)},
    ("FineTune", T, F): {"G9": ("Idle", T, F)},
    ("FineTune", R, F): {"G9": ("Idle", R, F)},
}


def test_full_transition_table():
    checked = 0
    for src, moves in TABLE.items():
        expected = {role: src for role in ROLES}
        for roles, dst in moves.items():
            for role in roles.split():
                expected[role] = dst
        for role in ROLES:
            got = transition(Mode(*src), role)
            assert (got.state, got.motion, got.control) == expected[role], (src, role)
            checked += 1
    assert checked == 8 * 12


def test_no_direct_transition_between_motion_states():
    for src in (Mode("Translate", T, C), Mode("Rotate", R, C), Mode("FineTune", T, F), Mode("FineTune", R, F)):
        for role in ROLES:
            assert transition(src, role).state in (src.state, "Idle")


def _fsm(**kw) -> FsmTeleop:
    return FsmTeleop(FsmConfig(roles={}, **kw))


def test_progressive_steps_compose_and_cancel():
    f = _fsm()
    f.onset("G11")                      # coarse
    f.onset("G1")                       # Idle -> Translate with one step on +x
    assert f.mode.state == "Translate" and f.steps.tolist() == [1, 0, 0]
    f.onset("G3")                       # seed 002: G1 then G3 -> (dp0, dp0, 0)
    assert f.steps.tolist() == [1, 1, 0]
    f.onset("G1")                       # repeated: faster
    f.onset("G2")                       # reverse: one step less
    assert f.steps.tolist() == [1, 1, 0]
    dp, drot = f.increment(None, 0.02, np.eye(3))  # one 50 Hz tick, motion sustained without holding
    np.testing.assert_allclose(dp, [0.0004, 0.0004, 0.0], atol=1e-15)
    np.testing.assert_allclose(drot, 0.0)
    dp, _ = f.increment(None, 0.05, np.eye(3))     # a 50 ms decision interval carries 2.5 ticks
    np.testing.assert_allclose(dp, [0.001, 0.001, 0.0], atol=1e-15)
    f.onset("G9")                       # pause: back to Idle, motion stops
    assert f.mode == Mode("Idle", T, C) and f.increment(None, 0.02, np.eye(3)) is None


def test_steps_saturate_at_max_steps():
    f = _fsm(max_steps=3)
    f.onset("G11")
    for _ in range(6):
        f.onset("G5")
    assert f.steps.tolist() == [0, 0, 3]


def test_fine_moves_only_while_held():
    f = _fsm()
    f.onset("G4")                                      # Idle (fine translation) -> FineTune
    dp, _ = f.increment("G4", 0.02, np.eye(3))
    np.testing.assert_allclose(dp, [0.0, -0.0004, 0.0], atol=1e-15)
    assert f.increment(None, 0.02, np.eye(3)) is None  # released: no motion
    f.onset("G10")                                     # not honoured outside Idle
    assert f.mode == Mode("FineTune", T, F)


R_BC = Rotation.from_euler("xyz", [20, -35, 60], degrees=True).as_matrix()
R_TB = Rotation.from_euler("xyz", [-50, 15, 110], degrees=True).as_matrix()


def test_translation_in_camera_frame():
    f = _fsm(R_BC=R_BC)
    dp_C = np.array([0.0004, -0.0008, 0.0012])
    np.testing.assert_allclose(f.translation_base(dp_C), R_BC.T @ dp_C, atol=1e-15)  # R_CB dp_C
    # and for the shipped camera: screen right (+x_C) is +y of the base
    shipped = load_config().sets["arm1_fsm"].fsm
    np.testing.assert_allclose(FsmTeleop(shipped).translation_base(np.array([1.0, 0, 0])), [0, 1, 0])


def test_gripper_rotation_in_camera_frame():
    f = _fsm(R_BC=R_BC, end_effector="gripper")
    dR_C = np.array([0.0016, 0.0, -0.0032])
    w = f.rotation_base(dR_C, R_TB)
    expected = R_BC.T @ Rotation.from_rotvec(dR_C).as_matrix() @ R_BC @ R_TB   # R_CB dR_C R_BC R_TB
    np.testing.assert_allclose(Rotation.from_rotvec(w).as_matrix() @ R_TB, expected, atol=1e-12)


def test_dexterous_hand_rotation_in_tool_frame():
    f = _fsm(R_BC=R_BC, end_effector="dexterous_hand")
    dR_T = np.array([0.0, 0.0016, 0.0016])
    w = f.rotation_base(dR_T, R_TB)
    expected = R_TB @ Rotation.from_rotvec(dR_T).as_matrix()                   # R_TB dR_T
    np.testing.assert_allclose(Rotation.from_rotvec(w).as_matrix() @ R_TB, expected, atol=1e-12)


def test_fsm_set_through_the_core_cues_every_mode_switch():
    cfg = load_config()
    core = Interpreter(cfg)
    core.set_name = "arm1_fsm"
    core._enter_set()
    # ring_little_flex = G11 (coarse), radial_deviation = G1 (+x_C), then rest: motion is sustained
    outs = run(core, stream([seg("ring_little_flex", 200), seg("rest", 100), seg("radial_deviation", 200),
                             seg("rest", 200), seg("thumb_flex", 150), seg("pinch", 150), seg("rest", 100)]))
    cues = feedback(outs)
    assert [(c.cue, c.duration_s, c.text) for c in cues] == [
        ("vibration", 0.5, "FSM Idle/coarse-translation"),
        ("vibration", 0.5, "FSM Translate/coarse-translation"),
        ("vibration", 0.5, "FSM Idle/coarse-translation"),
    ]
    cmds = commands(outs)
    deltas = [c for c in cmds if c[2] == "delta"]
    # Translate entered at the 3rd radial_deviation window; sustained until thumb_flex (G9) fires
    # at its 3rd window: windows 3-4 of G1, 4 of rest, 2 of thumb_flex = 8 deltas of 2.5 ticks on +y_B
    assert len(deltas) == 8
    for d in deltas:
        np.testing.assert_allclose(d[3]["dp"], [0.0, 0.001, 0.0], atol=1e-15)
    assert cmds[-1] == ("arm1", "FSM", "gripper", {"closure": 1.0})   # pinch = G12 closes
    states = [m.fsm_state for (k, _t), m in outs if k == "state"]
    assert states == ["Idle/fine-translation", "Idle/coarse-translation", "Translate/coarse-translation", "Idle/coarse-translation"]


def test_discrete_methods_switch_only_motion_and_move_only_while_held():
    """Seed 002 §3.3 Hybrid_Discrete / Camera / Base / Tool: G10 switches the motion mode,
    G1-G6 (or G1-G4, G7, G8) move one DOF at the base step while held, nothing is sustained."""
    for method in ("Hybrid_Discrete", "Camera", "Base", "Tool"):
        f = _fsm(method=method)
        assert f.mode == Mode("Discrete", T, F) and f.mode.label() == "Discrete/translation"
        for role in ("G9", "G11"):
            assert not f.onset(role)                     # no pause or coarse mode without the FSM
        f.onset("G1")
        assert f.increment(None, 0.02, np.eye(3)) is None   # released: no motion
        assert f.onset("G10") and f.mode.motion == R
        _, w = f.increment("G7", 0.02, np.eye(3))
        assert np.linalg.norm(w) == pytest.approx(0.0016, abs=1e-12)


def test_method_frames_translate_in_camera_base_or_tool():
    dp = np.array([0.0004, -0.0008, 0.0012])
    expected = {"Camera": R_BC.T @ dp, "Hybrid_Discrete": R_BC.T @ dp, "Base": dp, "Tool": R_TB @ dp}
    for method, want in expected.items():
        np.testing.assert_allclose(_fsm(R_BC=R_BC, method=method).translation_base(dp, R_TB), want, atol=1e-15)
    w = _fsm(R_BC=R_BC, method="Base").rotation_base(np.array([0.0, 0.0, 0.0016]), R_TB)
    np.testing.assert_allclose(w, [0.0, 0.0, 0.0016], atol=1e-15)           # R_TB' = dR_B R_TB
    w = _fsm(R_BC=R_BC, method="Tool", end_effector="gripper").rotation_base(np.array([0.0016, 0, 0]), R_TB)
    np.testing.assert_allclose(w, R_TB[:, 0] * 0.0016, atol=1e-15)          # about the tool's own x


def test_misalignment_metric_matches_seed_002_worked_examples():
    """Seed 002 §2.2.2: camera turned by theta about y_B: {B} gives M = theta for G2's x
    translation, {T} M = acos((R_BC R_TB)_11), {C} M = 0; rotation about z: {B} M = acos((R_BC)_33)."""
    theta = np.radians(35.0)
    R_y = Rotation.from_rotvec([0.0, theta, 0.0]).as_matrix()
    x = np.array([1, 0, 0])
    for method, want in (("Base", 35.0), ("Tool", np.degrees(np.arccos((R_y @ R_TB)[0, 0]))), ("Camera", 0.0),
                         ("Hybrid_Discrete", 0.0)):
        f = _fsm(R_BC=R_y, method=method)
        f.increment("G1", 0.02, R_TB)                    # +x_C, one fine step
        assert f.misalignment_deg["translation"] == pytest.approx(want, abs=1e-9), method
    f = _fsm(R_BC=R_y, method="Base")
    f.onset("G10")
    f.increment("G7", 0.02, R_TB)                        # roll: about z
    assert f.misalignment_deg["rotation"] == pytest.approx(np.degrees(np.arccos(R_y[2, 2])), abs=1e-9)
    # a dexterous hand's operator expects the tool's own axis: {C} misaligns, {T} does not
    for method, want in (("Camera", np.degrees(np.arccos((R_y @ R_TB @ [0, 0, 1]) @ [0, 0, 1]))), ("Tool", 0.0),
                         ("Hybrid_Discrete", 0.0)):
        f = _fsm(R_BC=R_y, method=method, end_effector="dexterous_hand")
        f.onset("G10")
        f.increment("G7", 0.02, R_TB)
        assert f.misalignment_deg["rotation"] == pytest.approx(want, abs=1e-6), method
    report = f.report()
    assert report["rotation_frame"] == "T" and report["misalignment_mean_deg"]["rotation"] == 0.0
    assert misalignment_deg(x, x) == 0.0


def test_fsm_method_is_read_from_the_command_set(tmp_path):
    src = (Path(load_config().path)).read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(src.replace("      end_effector: gripper\n", "      end_effector: gripper\n      method: Joystick\n"))
    with pytest.raises(ConfigError, match=r"bad.yaml:\d+: .*'Joystick' is not one of Hybrid_All, Hybrid_Discrete"):
        load_config(bad)
    good = tmp_path / "good.yaml"
    good.write_text(src.replace("      end_effector: gripper\n", "      end_effector: gripper\n      method: Tool\n"))
    assert load_config(good).sets["arm1_fsm"].fsm.method == "Tool"
