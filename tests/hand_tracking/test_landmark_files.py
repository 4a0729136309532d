"""Landmark files in both layouts drive the arm in PyBullet; MediaPipe's results parse the same."""

import numpy as np
import pytest

from hand_tracking.landmarks import HandPose, LandmarkError, SimHand, read_landmarks, result_landmarks, write_landmarks
from hand_tracking.servo import ServoMapper
from robot_agents.arm import SERVO_JOINTS, ArmCore
from tests.robot_agents.arm_helpers import T0, send

REF = HandPose()
MOVED = HandPose(palm_x=0.62, palm_y=0.44, size=0.135, rotation_deg=20.0, pitch_deg=15.0)
SCRIPT = [(0.5, REF), (1.0, MOVED), (0.5, MOVED),                    # reach out
          (0.4, HandPose(**{**MOVED.__dict__, "pinch": True})),      # pinch: close
          (0.4, MOVED),                                              # fingers part
          (0.4, HandPose(**{**MOVED.__dict__, "pinch": True})),      # pinch again: open
          (0.4, MOVED)]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("landmarks")
    frames = list(SimHand(SCRIPT, jitter=0.001, dropout=0.05, seed=3).frames())
    for layout in ("long", "wide"):
        write_landmarks(d / f"{layout}.csv", frames, layout)
    return d, frames


@pytest.mark.parametrize("layout", ["long", "wide"])
def test_both_layouts_read_back_the_same_frames(files, layout):
    d, frames = files
    got_layout, got = read_landmarks(d / f"{layout}.csv")
    assert got_layout == layout and len(got) == len(frames)
    for (t, a), (u, b) in zip(got, frames):
        assert t == pytest.approx(u)
        assert (a is None) == (b is None)
        if a is not None:
            np.testing.assert_allclose(a, b, atol=1e-6)
    assert sum(lm is None for _t, lm in got) > 0          # dropouts: frames without a hand


@pytest.mark.parametrize("layout", ["long", "wide"])
def test_a_landmark_file_drives_the_arm_and_pinch_works_the_gripper(files, layout):
    d, _ = files
    _, frames = read_landmarks(d / f"{layout}.csv")
    arm = ArmCore("arm-lm")
    arm.now_ns = T0
    mapper = ServoMapper()
    grip = []
    for t, lm in frames:
        arm.run(max(0.0, T0 / 1e9 + t - arm.now_ns / 1e9))
        servo = mapper.step(t, lm)
        if servo is not None:
            send(arm, "MM", "joints", servo_deg=[float(v) for v in servo])
        grip.append(arm.sim.gripper_closure())
        if abs(t - 2.15) < 0.02:                          # reached out and still open, before the pinch
            reached = arm.sim.joints().copy()
            applied = mapper.applied.copy()
    q0 = np.array(arm.world.home)
    for k, (joint, sign) in enumerate(SERVO_JOINTS):
        want = q0[joint] + sign * np.radians(applied[k] - 90.0)
        assert reached[joint] == pytest.approx(want, abs=0.03), (k, joint)
    assert np.all(np.abs(applied[:5] - 90.0) > 5.0), applied  # every descriptor moved its servo
    n = len(grip)
    assert max(grip[: n // 2]) < 0.1                      # open while reaching
    assert max(grip) > 0.9                                # the first pinch closed it
    assert grip[-1] < 0.1                                 # the second pinch opened it again
    arm.close()


def test_bad_files_name_file_line_and_field(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("frame,hand,landmark,x,y,z\n0,0,0,0.5,0.5,0\n0,0,21,0.5,0.5,0\n")
    with pytest.raises(LandmarkError, match=r"bad.csv:3: landmark: 21 is not 0..20"):
        read_landmarks(bad)
    bad.write_text("frame,hand,landmark,x,y,z\n0,0,0,0.5,oops,0\n")
    with pytest.raises(LandmarkError, match=r"bad.csv:2: y: expected a number, got 'oops'"):
        read_landmarks(bad)
    bad.write_text("frame,hand,landmark,x,y,z\n" + "".join(f"0,0,{j},0.5,0.5,0\n" for j in range(20)))
    with pytest.raises(LandmarkError, match=r"bad.csv: frame 0: landmark: missing \[20\]"):
        read_landmarks(bad)
    bad.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(LandmarkError, match=r"bad.csv:1: header: .* is neither long"):
        read_landmarks(bad)
    bad.write_text(",".join(f"{a}{i}" for i in range(21) for a in "xyz") + "\n" + ",".join(["0.5"] * 62) + "\n")
    with pytest.raises(LandmarkError, match=r"bad.csv:2: row: expected 63 landmark columns, got 62"):
        read_landmarks(bad)


def test_mediapipe_hand_landmarker_results_parse_to_the_same_array():
    """MediaPipe is installable here, its models are not: the adapter is tested on MediaPipe's own
    result classes; a missing model file is one clear line."""
    vision = pytest.importorskip("mediapipe.tasks.python.vision")
    from mediapipe.tasks.python.components.containers.landmark import NormalizedLandmark

    from hand_tracking.landmarks import MediaPipeHands, hand_landmarks

    lm = hand_landmarks(MOVED)
    result = vision.HandLandmarkerResult(handedness=[[]], hand_landmarks=[[NormalizedLandmark(x=float(x), y=float(y),
                                         z=float(z)) for x, y, z in lm]], hand_world_landmarks=[[]])
    np.testing.assert_allclose(result_landmarks(result), lm)
    assert result_landmarks(vision.HandLandmarkerResult([], [], [])) is None
    with pytest.raises(LandmarkError, match="no such model file"):
        MediaPipeHands("/nonexistent/hand_landmarker.task")
