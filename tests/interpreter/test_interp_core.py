"""The core stepped with scripted streams: selection, VJ / SP / PG / MM, safety, replay."""

import math

import numpy as np
import pytest

from interpreter.config import load_config
from interpreter.core import Interpreter
from protocol.messages import GestureDecision, ImuSample, Perception, RobotEvent, RobotState, decode, encode
from tests.interpreter.interp_stream import T0, commands, feedback, run, seg, stream

UP = (0.0, 80.0, 0.0)  # forearm vertical: the CS pose
# the arm's table (robot_agents/worlds/table.yaml): can and block stand 8 cm apart
OBJECTS = ({"id": "cube", "cls": "cube", "position": (0.5, -0.22, 0.02), "size": (0.04, 0.04, 0.04)},
           {"id": "can", "cls": "can", "position": (0.55, 0.06, 0.04), "size": (0.05, 0.05, 0.08)},
           {"id": "block", "cls": "block", "position": (0.55, 0.14, 0.03), "size": (0.03, 0.05, 0.06)})


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def aim(target, shoulder):
    d = [a - b for a, b in zip(target, shoulder)]
    return (0.0, math.degrees(math.atan2(d[2], math.hypot(d[0], d[1]))), math.degrees(math.atan2(d[1], d[0])))


def scripted(cfg):
    """select rover 1 -> forward with rising force -> rest -> point at the floor -> select the arm ->
    scan -> point at object 2 (pick up) -> put down -> select the hand -> close index -> open."""
    core = Interpreter(cfg)
    part1 = stream([seg("rest", 200), seg("point", 300, forearm=UP), seg("rest", 200),
                    seg("fist", 1000, rho=(0.5, 3.5), rho_range=(1.0, 3.0)), seg("rest", 300),
                    seg("point", 300, forearm=(0, -30, 0)), seg("rest", 200),
                    seg("fist", 300, forearm=UP), seg("rest", 200), seg("supination", 300), seg("rest", 200)])
    t = part1[-1].t_ns
    pointing = aim(OBJECTS[1]["position"], cfg.robots["arm1"].shoulder)
    part2 = stream([seg("point", 300, forearm=pointing), seg("rest", 200), seg("pronation", 300),
                    seg("rest", 200), seg("open_hand", 300, forearm=UP), seg("rest", 200),
                    seg("index_flex", 200), seg("open_hand", 200), seg("rest", 200)], t0=t)
    outs = run(core, part1) + core.step(Perception(t_ns=t, objects=OBJECTS), "arm1") + run(core, part2)
    return core, outs


def test_scripted_sequence_gives_exactly_the_expected_commands(cfg):
    core, outs = scripted(cfg)
    # fist for 1 s: 20 windows, rho = 0.5 + 3 k / 20 for k = 1..20; eq. 1 over [1, 3] -> [0.1, 1.0] m/s
    rho = [0.5 + 3.0 * k / 20 for k in range(1, 21)]
    speeds = [0.1 if r < 1 else 1.0 if r > 3 else 0.1 + 0.45 * (r - 1.0) for r in rho]
    goal_x = -2.0 + (1.4 / math.sin(math.radians(30))) * math.cos(math.radians(30))
    expected = (
        [("rover1", "VJ", "drive", {"linear": pytest.approx(v), "angular": 0.0}) for v in speeds]
        + [("rover1", "VJ", "stop", {}),
           ("rover1", "PG", "goal", {"position": pytest.approx((goal_x, 0.0, 0.0))}),
           ("rover1", "CTL", "release", {}),  # the robot left behind is freed; its goal carries on
           ("arm1", "SP", "scan", {}),
           ("arm1", "PG", "pick", {"object_id": "can"}),
           ("arm1", "SP", "put_down", {}),
           ("arm1", "CTL", "release", {})]
        + [("hand1", "MM", "fingers", {"closure": (1.0, 0.0, 0.0, 0.0)})] * 4
        + [("hand1", "MM", "fingers", {"closure": (0.0, 0.0, 0.0, 0.0)})] * 4
    )
    assert commands(outs) == expected
    assert speeds[3] == pytest.approx(0.145) and goal_x == pytest.approx(0.42487, abs=1e-5)
    cues = [(f.cue, f.text) for f in feedback(outs)]
    assert cues == [("vibration", "command set rover1: robot rover1"),
                    ("vibration", "command set arm1: robot arm1"),
                    ("vibration", "command set hand1: robot hand1")]
    assert core.status()["selected_robot"] == "hand1"


def test_replay_gives_identical_command_streams(cfg):
    # a recording: the wire bytes of a live-like stream (mixed gestures, pitch changes, rejections)
    segs = [seg("fist", 400, rho=(0.2, 4.0), rho_range=(1.0, 3.0)), seg("wrist_flexion", 300, forearm=(0, -40, 5)),
            seg("wrist_flexion", 300, forearm=(0, -70, 5)), seg("fist", 100, rejected=True),
            seg("point", 200, forearm=(0, -25, -15)), seg("pinch", 200, forearm=UP), seg("fist", 300, rho=(1, 2))]
    recording = [encode(m) for m in stream(segs)]

    def replay():
        core = Interpreter(cfg)
        return [(k, encode(m)) for b in recording for k, m in core.step(decode(b))]
    a, b = replay(), replay()
    assert len([k for k, _m in a if k[0] == "cmd"]) > 20 and a == b
    a, b = [(k, encode(m)) for k, m in scripted(cfg)[1]], [(k, encode(m)) for k, m in scripted(cfg)[1]]
    assert len(a) > 40 and a == b


def test_commands_carry_ttl_source_and_increasing_seq_per_robot(cfg):
    _core, outs = scripted(cfg)
    cmds = [(t, m) for (k, t), m in outs if k == "cmd"]
    for robot in ("rover1", "arm1", "hand1"):
        seqs = [m.seq for t, m in cmds if t == robot]
        assert seqs == list(range(1, len(seqs) + 1))
    assert {m.ttl_ms for _t, m in cmds} == {cfg.safety.ttl_ms} and {m.source for _t, m in cmds} == {"i1"}
    assert all(m.decision_t_ns == m.t_ns > T0 for _t, m in cmds)


def test_eq6_selection_needs_pitch_above_60_and_the_debounce(cfg):
    def select(pitch, ms):
        core = Interpreter(cfg)
        outs = run(core, stream([seg("pinch", ms, forearm=(0, pitch, 0))]))
        return core.set_name, commands(outs)
    assert select(61, 150) == ("rover2", [("rover1", "CTL", "release", {})])  # 3 windows: switched
    assert select(61, 100)[0] == "rover1"                                    # 2 windows: not yet
    assert select(60, 300) == ("rover1", [])                                 # 60 is not above 60


def test_c15_is_a_continuous_left_turn_above_minus_60_and_a_90_degree_turn_at_or_below(cfg):
    core = Interpreter(cfg)
    above = commands(run(core, stream([seg("wrist_flexion", 150, forearm=(0, -59, 0), rho=(2, 2),
                                           rho_range=(1, 3))])))
    assert above == [("rover1", "VJ", "drive", {"linear": 0.0, "angular": pytest.approx(0.7)})] * 3
    for pitch in (-60, -75):
        core = Interpreter(cfg)
        got = commands(run(core, stream([seg("wrist_flexion", 400, forearm=(0, pitch, 0))])))
        assert got == [("rover1", "SP", "turn_left_90", {})]  # once per onset, not per window


def test_sp_fires_once_per_onset_after_the_debounce(cfg):
    core = Interpreter(cfg)
    outs = run(core, stream([seg("supination", 100), seg("rest", 100), seg("supination", 500),
                             seg("rest", 50), seg("supination", 150)]))
    assert commands(outs) == [("rover1", "SP", "u_turn", {})] * 2


def test_vj_switching_direction_and_rejected_windows_stop(cfg):
    core = Interpreter(cfg)
    outs = run(core, stream([seg("fist", 100, rho=(5, 5), rho_range=(1, 3)), seg("open_hand", 50),
                             seg("fist", 50, rejected=True)]))
    assert commands(outs) == [("rover1", "VJ", "drive", {"linear": 1.0, "angular": 0.0})] * 2 + [
        ("rover1", "VJ", "drive", {"linear": -0.1, "angular": 0.0}),
        ("rover1", "VJ", "stop", {})]


def test_stream_lost_stops_the_robot_at_once_and_once(cfg):
    core = Interpreter(cfg)
    outs = run(core, stream([seg("fist", 100, rho=(5, 5), rho_range=(1, 3)),
                             seg("rest", 200, rejected=True, reason="stream_lost"),
                             seg("fist", 50, rho=(5, 5), rho_range=(1, 3))]))
    drive = ("rover1", "VJ", "drive", {"linear": 1.0, "angular": 0.0})
    # the first "stream lost" stops the rover explicitly (no wait for its deadman); the next
    # three announcements add nothing; the returning stream drives again
    assert commands(outs) == [drive] * 2 + [("rover1", "STOP", "stop", {})] + [drive]
    assert [f.text for f in feedback(outs)] == ["sleeve stream lost"]
    assert core.counts["stream_lost"] == 4


def test_pg_rejected_and_no_object_feedback(cfg):
    core = Interpreter(cfg)
    outs = run(core, stream([seg("point", 150, forearm=(0, -3, 0))]))   # 1.4 / sin 3 deg = 26.75 m
    assert commands(outs) == []
    assert feedback(outs)[0].text == "PG rejected: the ray meets the ground 26.8 m away, beyond 15 m"
    core.set_name = "arm1"
    core._enter_set()
    core.step(Perception(t_ns=T0, objects=OBJECTS), "arm1")
    outs = run(core, stream([seg("point", 150, forearm=(0, 10, 60))], t0=T0 + 10**9))
    assert commands(outs) == [] and feedback(outs)[0].text.startswith("no object: best cosine")


def test_mm_end_effector_follows_the_arm_relative_to_the_entry_pose(cfg):
    core = Interpreter(cfg)
    core.set_name = "arm1"
    core._enter_set()
    core.step(RobotState(t_ns=T0, kind="arm", pose=(0.3, 0.1, 0.4, 0, 0, 0)), "arm1")
    # pinch held: forearm level at entry, then raised to +30 deg (upper arm hanging)
    outs = run(core, stream([seg("pinch", 100), seg("pinch", 300, forearm=(0, 30, 0))], t0=T0 + 10**9))
    ee = [c[3]["position"] for c in commands(outs)]
    L = 0.3
    raised = np.array([0.3, 0.1, 0.4]) + L * np.array([math.cos(math.radians(30)) - 1, 0, 0.5])
    np.testing.assert_allclose(ee[0], [0.3, 0.1, 0.4], atol=1e-12)   # reference pose at MM entry
    np.testing.assert_allclose(ee[-1], raised, atol=1e-12)             # after the 3-sample mean settles
    # 50 ms windows are above the 30 ms rate limit: one command per window, 8 windows
    assert len(ee) == 8


def test_grasp_force_becomes_vibration_intensity(cfg):
    core = Interpreter(cfg)
    def hand(t, f):
        return RobotState(t_ns=t, kind="hand", extra={"finger_force_n": f})
    assert feedback(core.step(hand(T0, [2.0, 2.0, 1.0, 1.0]), "hand1")) == []   # not the selected robot
    core.set_name = "hand1"
    core._enter_set()
    cue = feedback(core.step(hand(T0, [2.0, 2.0, 1.0, 1.0]), "hand1"))[0]
    assert (cue.cue, cue.intensity, cue.duration_s) == ("vibration", 0.3, 0.5)   # 6 N of a 20 N full scale
    assert cue.text == "hand1: grasp force 6.0 N"
    assert feedback(core.step(hand(T0 + 10**8, [2.0, 2.0, 1.0, 1.1]), "hand1")) == []  # same step: quiet
    assert feedback(core.step(hand(T0 + 4 * 10**8, [2.0, 2.0, 1.0, 1.0]), "hand1"))[0].intensity == 0.3  # renewed
    assert feedback(core.step(hand(T0 + 5 * 10**8, [0.0] * 4), "hand1"))[0].intensity == 0.0    # released
    core.set_name = "arm1"
    core._enter_set()
    outs = core.step(RobotEvent(t_ns=T0, event="grasp_result", data={"grasp_force_n": 10.0}), "arm1")
    assert feedback(outs)[0].intensity == 0.5
    outs = core.step(RobotEvent(t_ns=T0, event="goal_failed", detail="ledge ahead"), "rover1")
    assert feedback(outs)[0].text == "rover1: goal_failed ledge ahead"


def test_state_is_emitted_on_every_change(cfg):
    core = Interpreter(cfg)
    outs = run(core, stream([seg("rest", 100), seg("fist", 150, forearm=UP)]))
    states = [(m.command_set, m.selected_robot) for (k, _t), m in outs if k == "state"]
    assert states == [("rover1", "rover1"), ("arm1", "arm1")]


def test_robot_ids_are_configurable(cfg):
    renamed = cfg.with_robot_ids({"arm1": "arm7"})
    assert renamed.sets["arm1"].robot == "arm7" and renamed.sets["arm1_fsm"].robot == "arm7"
    core = Interpreter(renamed)
    outs = run(core, stream([seg("fist", 150, forearm=UP), seg("supination", 150)]))
    assert commands(outs)[-1] == ("arm7", "SP", "scan", {})
    with pytest.raises(ValueError, match="share one id"):
        cfg.with_robot_ids({"rover1": "rover2"})
    with pytest.raises(ValueError, match="no robot 'rover3'"):
        cfg.with_robot_ids({"rover3": "rover4"})


def test_myo8_sets(cfg):
    core = Interpreter(load_config(cfg.path.replace("biosleeve16", "myo8")))
    # myo8's gates: a sure window (confidence >= 0.75, the default in stream()), active muscles (rho_norm >= 0.05)
    on = {"rho_norm": 0.5}
    outs = run(core, stream([seg("wrist_flexion", 300, forearm=(0, -70, 0), **on), seg("rest", 50),
                             seg("fist", 300, forearm=UP, **on),
                             seg("radial_deviation", 300, forearm=(0, -40, 0), **on)]))
    assert [c[:3] for c in commands(outs)] == [("rover1", "SP", "turn_left_90"), ("rover1", "CTL", "release")]
    assert feedback(outs)[-1].text.startswith("no object")  # the arm perceives nothing yet


def test_a_rules_onset_windows_holds_its_first_command_back(cfg):
    """myo8's arm gripper rules: continuous, but only after 3 windows of the gesture (a misread
    window inside a held wrist flexion must not close the gripper)."""
    from dataclasses import replace

    core = Interpreter(replace(load_config(cfg.path.replace("biosleeve16", "myo8")), initial_set="arm1"))
    on = {"rho_norm": 0.5}
    outs = run(core, stream([seg("rest", 100), seg("fist", 2 * 50, **on), seg("rest", 100)]))
    assert not [c for c in commands(outs) if c[2] == "gripper"]  # two windows: nothing
    outs = run(core, stream([seg("fist", 5 * 50, **on)], t0=T0 + 10**9))
    grips = [c for c in commands(outs) if c[2] == "gripper"]
    assert len(grips) == 3 and grips[0][3]["closure"] == 1.0  # windows 3, 4 and 5
    assert core.cfg.sets["arm1"].rules[2].onset(3) == 3 and core.cfg.sets["arm1"].rules[1].onset(3) == 1


# -- bad input: a clear message and the core keeps going ---------------------

def test_unknown_gesture_is_counted_and_named(cfg):
    core = Interpreter(cfg)
    assert core.step(GestureDecision(t_ns=T0, class_name="salute")) == [
        (("state", "i1"), core.state_message(T0))]
    assert core.counts["unknown_gesture"] == 1
    assert "gesture 'salute' is not in vocabulary biosleeve16" in core.last_error
    assert commands(run(core, stream([seg("fist", 50, rho=(2, 2), rho_range=(1, 3))])))[0][2] == "drive"


def test_nan_angle_is_ignored_and_the_last_valid_angles_hold(cfg):
    core = Interpreter(cfg)
    core.step(ImuSample(t_ns=T0, forearm=(0.0, -45.0, 0.0)))
    core.step(ImuSample(t_ns=T0 + 10**7, forearm=(0.0, float("nan"), 0.0)))
    assert core.counts["invalid_imu"] == 1 and "not finite" in core.last_error
    for k in range(1, 4):
        outs = core.step(GestureDecision(t_ns=T0 + k * 5 * 10**7, class_name="point"))
    # the goal uses pitch -45 from the shoulder at (-2, 0, 1.4): 1.4 m ahead
    assert commands(outs) == [("rover1", "PG", "goal", {"position": pytest.approx((-0.6, 0.0, 0.0))})]


def test_stale_and_out_of_order_decisions_are_ignored(cfg):
    core = Interpreter(cfg)
    core.step(ImuSample(t_ns=T0 + 10**9))
    assert core.step(GestureDecision(t_ns=T0, class_name="fist")) == []
    assert core.counts["stale"] == 1 and "older than the newest input" in core.last_error
    assert commands(core.step(GestureDecision(t_ns=T0 + 10**9, class_name="fist")))[0][2] == "drive"
    assert commands(core.step(GestureDecision(t_ns=T0 + 10**9, class_name="fist"))) == []
    assert core.counts["out_of_order"] == 1
    assert commands(core.step(GestureDecision(t_ns=T0 + 10**9 + 5 * 10**7, class_name="fist")))[0][2] == "drive"


def test_lost_arm_angles_disable_pitch_conditions_and_pg(cfg):
    core = Interpreter(cfg)
    core.step(ImuSample(t_ns=T0, forearm=(0.0, -70.0, 0.0)))
    later = T0 + 10**9  # the angles are 1 s old: lost
    outs = []
    for k in range(3):
        outs += core.step(GestureDecision(t_ns=later + k * 5 * 10**7, class_name="point"))
    assert commands(outs) == [] and feedback(outs)[0].text == "PG rejected: no arm angles"
