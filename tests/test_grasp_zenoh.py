"""Seed 001's grasp across processes over real Zenoh on loopback: the sleeve agent calibrates,
the interpreter takes its grasp channels from the sleeve's calibration report (asked for when
it comes up, and put again when the sleeve is calibrated anew), and a fist performed on the
simulated sleeve closes the gripper through the sleeve's filtered EMG stream."""

import json

from protocol.keys import Keys
from protocol.messages import RobotCommand, decode
from tests.conftest import endpoint, free_port, open_client, wait_for
from tests.sleeve_edge.test_agent_zenoh import status

K = Keys()
SCRIPT = """
vocabulary: biosleeve16
calibration: {seconds_per_gesture: 2, gestures: [rest, fist, wrist_extension], force: [0.6, 1.0]}
timeline:
  - {gesture: rest, duration_s: 5.0, force: 0.5}
"""
SETS = """
vocabulary: biosleeve16
robots:
  arm1: {kind: arm, shoulder: [-0.8, 0.0, 1.4]}
select: {gestures: {}}
initial_set: arm1_grasp
sets:
  arm1_grasp:
    robot: arm1
    grasp: {window_ms: 200, step_ms: 50, onset: 3.0, release: 3.0}
"""


def test_the_interpreter_grasps_with_the_channels_the_sleeve_calibrated(procs, tmp_path):
    (tmp_path / "op.yaml").write_text(SCRIPT)
    (tmp_path / "sets.yaml").write_text(SETS)
    port = free_port()
    sleeve = procs.sleevelink("sleeve", "--id", "s1", "--source", "sim", "--script", str(tmp_path / "op.yaml"),
                              "--model-dir", str(tmp_path / "models"), "--listen", endpoint(port))
    session = open_client(port)
    wait_for(lambda: sleeve.poll() is not None or status(session, "sleeve", "s1").get("calibration") == "from script",
             timeout=120, what="the sleeve calibrated from its script")
    first = status(session, "sleeve", "s1")["model_id"]
    # the interpreter comes up after the report was put: it asks the sleeve for it
    interp = procs.sleevelink("interpreter", "--id", "i1", "--sleeve", "s1", "--command-sets", str(tmp_path / "sets.yaml"),
                              "--connect", endpoint(port))

    def grasp():
        if interp.poll() is not None:
            return {"exited": True}
        replies = [r.ok for r in session.get(K.status("interpreter", "i1"), timeout=5.0) if r.ok]
        return json.loads(replies[0].payload.to_bytes()).get("grasp", {}) if replies else {}  # not up yet

    wait_for(lambda: grasp().get("calibration") == first or "exited" in grasp(), timeout=120,
             what="the interpreter took the sleeve's calibration")
    channels = grasp()["sets"]["arm1_grasp"]
    assert channels["flexor"]["channel"] != channels["extensor"]["channel"]
    assert channels["flexor"]["max"] > channels["flexor"]["min"]

    closures: list[float] = []
    sub = session.declare_subscriber(K.robot_cmd("arm1"), lambda s: closures.extend(
        [m.args["closure"]] if (m := decode(s.payload.to_bytes(), RobotCommand)).name == "gripper" else []))

    def ask(**req):
        r = list(session.get(K.sleeve_calibration("s1"), payload=json.dumps(req), timeout=30.0))
        return json.loads(r[0].ok.payload.to_bytes())

    assert ask(action="perform", gesture="fist", seconds=2.0)["ok"]
    wait_for(lambda: closures and max(closures) > 0.5, timeout=60, what="a fist closing the gripper")
    assert ask(action="perform", gesture="wrist_extension", seconds=1.5)["ok"]
    wait_for(lambda: closures[-1] == 0.0, timeout=60, what="the wrist extension opening it")
    sub.undeclare()

    # calibrated anew over Zenoh: the report is put, and the interpreter follows it
    assert ask(action="start")["ok"]
    for g in ("rest", "fist", "wrist_extension"):
        assert ask(action="record", gesture=g, seconds=1.5)["ok"]
        wait_for(lambda: not ask(action="status")["recording"], timeout=30, what=f"recording {g}")
    second = ask(action="train")["model_id"]
    assert second != first
    wait_for(lambda: grasp().get("calibration") == second, timeout=60, what="the interpreter took the new calibration")
    assert sleeve.poll() is None and interp.poll() is None
    session.close()
