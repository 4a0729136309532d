"""The hand-tracking agent and the arm agent as their own processes over real Zenoh on loopback:
a landmark file drives the arm's joints, and the pinches close then open its gripper."""

import time

import numpy as np

from hand_tracking.landmarks import SimHand, write_landmarks
from protocol.keys import Keys
from protocol.messages import RobotState, decode
from tests.conftest import endpoint, free_port, open_client, wait_for
from tests.hand_tracking.test_landmark_files import SCRIPT

K = Keys()


def test_a_wide_landmark_file_drives_the_arm_agent(procs, tmp_path):
    path = tmp_path / "hand.csv"
    write_landmarks(path, list(SimHand(SCRIPT, seed=1).frames()), "wide")
    port = free_port()
    arm = procs.sleevelink("robot", "arm", "--id", "arm1", "--listen", endpoint(port))
    session = open_client(port, timeout=120)  # startup only: generous for a loaded machine
    states: list[RobotState] = []
    sub = session.declare_subscriber(K.robot_state("arm1"), lambda s: states.append(decode(s.payload.to_bytes())))
    wait_for(lambda: arm.poll() is not None or states, timeout=120, what="arm state")
    cam = procs.sleevelink("hand-tracking", "--id", "cam1", "--source", f"file:{path}", "--robot", "arm1",
                           "--connect", endpoint(port))
    wait_for(lambda: cam.poll() is not None or any(s.extra.get("gripper_closure", 0) > 0.9 for s in states),
             timeout=120, what="gripper closed by the first pinch")
    wait_for(lambda: cam.poll() is not None or states[-1].extra["gripper_closure"] < 0.1,
             timeout=60, what="gripper opened by the second pinch")
    time.sleep(0.2)
    sub.undeclare()
    home = np.array([0.0, -0.6, 0.0, -2.4, 0.0, 1.8, 0.785])  # table.yaml
    moved = max(float(np.abs(np.array(s.joints[:7]) - home).max()) for s in states)
    assert moved > 0.1 and cam.poll() is None and arm.poll() is None
    assert any(s.mode == "mm" for s in states)
    session.close()
