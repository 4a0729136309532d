"""The hand-tracking agent and the arm agent as their own processes over real Zenoh on loopback:
a landmark file drives the arm's joints, and the pinches close then open its gripper."""

import time

import numpy as np

from hand_tracking.landmarks import SimHand, write_landmarks
from tests.conftest import ARM_HOME, endpoint, start_arm_agent, wait_for
from tests.hand_tracking.test_landmark_files import SCRIPT


def test_a_wide_landmark_file_drives_the_arm_agent(procs, tmp_path):
    path = tmp_path / "hand.csv"
    write_landmarks(path, list(SimHand(SCRIPT, seed=1).frames()), "wide")
    port, arm, session, states, sub = start_arm_agent(procs)
    cam = procs.sleevelink("hand-tracking", "--id", "cam1", "--source", f"file:{path}", "--robot", "arm1",
                           "--connect", endpoint(port))
    wait_for(lambda: cam.poll() is not None or any(s.extra.get("gripper_closure", 0) > 0.9 for s in states),
             timeout=120, what="gripper closed by the first pinch")
    wait_for(lambda: cam.poll() is not None or states[-1].extra["gripper_closure"] < 0.1,
             timeout=60, what="gripper opened by the second pinch")
    time.sleep(0.2)
    sub.undeclare()
    moved = max(float(np.abs(np.array(s.joints[:7]) - np.array(ARM_HOME)).max()) for s in states)
    assert moved > 0.1 and cam.poll() is None and arm.poll() is None
    assert any(s.mode == "mm" for s in states)
    session.close()
