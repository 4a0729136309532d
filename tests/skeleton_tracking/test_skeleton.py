"""Seed 001 eqs. 1-9 against hand-computed angles, the mimicry core, and the sources."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from skeleton_tracking.angles import JointMimic, arm_angles
from skeleton_tracking.sources import COLUMNS, SimArm, SkeletonError, read_skeleton, result_joints, write_skeleton


def test_horizontal_upper_arm_forearm_up():
    # b = a = 0.3, c = √0.18 → j2 = acos(0) = π/2; ed = 0.1, d = 0.4 → j3 = acos(-1) = π
    q = arm_angles((0, 0, 0), (0.3, 0, 0), (0.3, 0.3, 0), (0.3, 0.4, 0))
    assert q == pytest.approx([0.0, 0.0, math.pi / 2, math.pi])


def test_oblique_arm():
    # elbow (0.1, -0.2, 0.1): Tn = atan(0.1/0.1) = π/4 (eq. 8), j1 = atan(0.2/√0.02) = atan √2 (eq. 9);
    # e→sh · e→w = 0 and w→e · w→h = 0: both right angles (eqs. 6, 7)
    e = np.array([0.1, -0.2, 0.1])
    w = e + [0.1, 0.0, -0.1]
    q = arm_angles((0, 0, 0), e, w, w + [0.0, -0.1, 0.0])
    assert q == pytest.approx([math.pi / 4, math.atan(math.sqrt(2)), math.pi / 2, math.pi / 2])


def test_sim_arm_angles_are_its_own_pose():
    sim = SimArm()
    for t in (0.0, 0.7, 2.3):
        flex = 0.6 + 0.3 * math.sin(2 * math.pi * t / 4.0)
        abd = 0.5 + 0.3 * math.sin(2 * math.pi * t / 5.0)
        bend = 0.7 + 0.5 * math.sin(2 * math.pi * t / 3.0)
        j = sim.pose(t)
        assert arm_angles(j["shoulder"], j["elbow"], j["wrist"], j["hand"]) == pytest.approx(
            [abd, flex, math.pi - bend, math.pi])


def test_mimic_speed_acceleration_and_hold_last_valid():
    def joints(elbow_y):  # only j1 changes: elbow (0.3, -y, 0) → j1 = atan(y / 0.3)
        e = np.array([0.3, -elbow_y, 0.0])
        return {"shoulder": np.zeros(3), "elbow": e, "wrist": e + [0.3, 0, 0], "hand": e + [0.4, 0, 0]}

    m = JointMimic()
    ys = (0.0, 0.03, 0.09)
    outs = [m.step(0.1 * i, joints(y)) for i, y in enumerate(ys)]
    j1 = [math.atan(y / 0.3) for y in ys]
    assert outs[0].qd[1] == 0.0
    assert outs[1].qd[1] == pytest.approx((j1[1] - j1[0]) / 0.1)
    assert outs[2].qd[1] == pytest.approx((j1[2] - j1[1]) / 0.1)
    assert outs[2].qdd[1] == pytest.approx(((j1[2] - j1[1]) - (j1[1] - j1[0])) / 0.01)
    lost = m.step(0.3, None)
    assert not lost.tracked and lost.q == pytest.approx(outs[2].q) and not lost.qd.any()
    back = m.step(0.4, joints(0.09))  # first frame after the loss: no speed from across the gap
    assert back.tracked and not back.qd.any() and m.lost_frames == 1


def test_csv_round_trip_with_dropouts(tmp_path):
    frames = list(SimArm(seconds=1.0, dropout=0.2, seed=3).frames())
    assert any(j is None for _, j in frames)
    path = tmp_path / "arm.csv"
    write_skeleton(path, frames)
    back = read_skeleton(path)
    assert len(back) == len(frames)
    for (t, a), (u, b) in zip(frames, back):
        assert u == pytest.approx(t, abs=1e-6)
        assert (a is None) == (b is None)
        if a is not None:
            assert b["elbow"] == pytest.approx(a["elbow"], abs=1e-6)


def test_csv_bad_cell_names_line_and_field(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text(",".join(COLUMNS) + "\n" + ",".join(["0"] * 3 + ["x"] + ["0"] * 12) + "\n")
    with pytest.raises(SkeletonError, match=r"bad.csv:2: shoulder_z: 'x' is not a number"):
        read_skeleton(path)


def test_mediapipe_world_landmarks_parsed():
    marks = [SimpleNamespace(x=0.0, y=0.0, z=0.0) for _ in range(33)]
    marks[12] = SimpleNamespace(x=0.2, y=-0.5, z=0.0)  # right shoulder, y down
    marks[14] = SimpleNamespace(x=0.5, y=-0.5, z=0.0)
    marks[16] = SimpleNamespace(x=0.5, y=-0.8, z=0.0)
    marks[20] = SimpleNamespace(x=0.5, y=-0.9, z=0.0)
    marks[23] = SimpleNamespace(x=0.1, y=0.1, z=0.0)
    marks[24] = SimpleNamespace(x=-0.1, y=0.1, z=0.0)  # hips' midpoint (0, 0.1, 0) y down: the torso
    j = result_joints(SimpleNamespace(pose_world_landmarks=[marks]))
    assert j["torso"] == pytest.approx([0, 0, 0])
    # y flipped up (0.5, torso -0.1), then relative to the torso: 0.5 - (-0.1) = 0.6
    assert j["shoulder"] == pytest.approx([0.2, 0.6, 0.0])
    assert j["wrist"] == pytest.approx([0.5, 0.9, 0.0])
    assert arm_angles(j["shoulder"], j["elbow"], j["wrist"], j["hand"]) == pytest.approx(
        [0.0, 0.0, math.pi / 2, math.pi])
    assert result_joints(SimpleNamespace(pose_world_landmarks=[])) is None
    with pytest.raises(SkeletonError, match="5 landmarks"):
        result_joints(SimpleNamespace(pose_world_landmarks=[marks[:5]]))


@pytest.mark.slow
def test_sim_arm_drives_the_panda():
    """The simulated person's frames as the agent's MM human_arm commands, into the arm's core."""
    from robot_agents.arm import ArmCore, human_arm_targets
    from skeleton_tracking.agent import human_arm_command

    core = ArmCore("arm1")
    try:
        mimic = JointMimic()
        sim = SimArm(seconds=2.0, noise_m=0.0, dropout=0.0)
        frames = list(sim.frames())
        frames += [(2.0 + i / sim.fps, None) for i in range(30)]  # then tracking is lost for 1 s: the arm holds
        seen = []
        for seq, (t, joints) in enumerate(frames, start=1):
            desired = mimic.step(t, joints)
            assert core.handle(human_arm_command(desired, seq, core.now_ns, "test"), core.now_ns) == []
            core.run(1 / sim.fps)  # 30 fps frames, 240 Hz physics
            seen.append(core.sim.joints())
        want = np.clip(human_arm_targets(desired.q, core.world.home), core.sim.q_lo, core.sim.q_hi)
        assert not desired.tracked and core.sim.joints() == pytest.approx(want, abs=0.02)
        seen = np.array(seen)  # the person's flexion swings 0.6 → 0.9 → 0.6 rad in these 2 s
        assert np.ptp(seen[:, 1]) > 0.2 and np.ptp(seen[:, 0]) > 0.2
    finally:
        core.close()


def test_a_missing_model_file_is_one_line_for_both_trackers():
    """The camera loop is one piece (runtime/mediapipe_video.py); each tracker raises its own error."""
    from hand_tracking.landmarks import LandmarkError, MediaPipeHands
    from skeleton_tracking.sources import MediaPipePose, SkeletonError

    with pytest.raises(SkeletonError, match=r"^mediapipe:/none/pose.task: no such model file \(download a pose"):
        MediaPipePose("/none/pose.task")
    with pytest.raises(LandmarkError, match=r"^mediapipe:/none/hand.task: no such model file \(download hand_"):
        MediaPipeHands("/none/hand.task")
