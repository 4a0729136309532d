"""The skeleton agent and the arm agent as their own processes over real Zenoh on loopback: a skeleton
file of the simulated person drives the arm's joints 1, 2, 4 and 6, and the agent says what it did."""

import json
import subprocess

import numpy as np

from protocol.keys import Keys
from robot_agents.arm import human_arm_targets
from skeleton_tracking.angles import arm_angles
from skeleton_tracking.sources import SimArm, write_skeleton
from tests.conftest import ARM_HOME, ROOT, SLEEVELINK, endpoint, start_arm_agent, wait_for

K = Keys()
MAPPED, UNMAPPED = [0, 1, 3, 5], [2, 4, 6]


def status(session, kind, aid):
    replies = list(session.get(K.status(kind, aid), timeout=5.0))
    return json.loads(replies[0].ok.payload.to_bytes())


def test_a_skeleton_file_drives_the_arm_agent(procs, tmp_path):
    sim = SimArm(seconds=3.0, noise_m=0.002, dropout=0.05, seed=2)
    frames = list(sim.frames())
    still = sim.pose(3.0)  # then the person holds still for 3 s, tracking lost for a moment in between
    frames += [(3.0 + i / sim.fps, None if 30 <= i < 36 else still) for i in range(90)]
    path = tmp_path / "skeleton.csv"
    write_skeleton(path, frames)
    # flexion 0.3, abduction 0.32, elbow bend 0.7, the hand in line: targets inside the joint limits
    want = human_arm_targets(arm_angles(still["shoulder"], still["elbow"], still["wrist"], still["hand"]), ARM_HOME)

    port, arm, session, states, sub = start_arm_agent(procs)
    skel = procs.sleevelink("skeleton", "--id", "skel1", "--source", f"file:{path}", "--robot", "arm1",
                            "--connect", endpoint(port))

    def settled():
        return arm.poll() is not None or skel.poll() is not None or (
            states[-1].mode == "mm" and np.abs(np.array(states[-1].joints)[MAPPED] - want[MAPPED]).max() < 0.03)

    wait_for(settled, timeout=120, what="the arm's joints 1, 2, 4, 6 at the still pose's targets")
    assert arm.poll() is None and skel.poll() is None
    joints = np.array([s.joints[:7] for s in states])
    assert np.ptp(joints[:, 0]) > 0.2 and np.ptp(joints[:, 1]) > 0.2  # it followed the swing first
    assert np.abs(joints[:, UNMAPPED] - np.array(ARM_HOME)[UNMAPPED]).max() < 0.02  # the others stayed home
    sub.undeclare()

    def ended():
        report = status(session, "skeleton", "skel1")
        return report if report["tracking"] == "ended" else None

    report = wait_for(ended, timeout=60, what="the skeleton agent at the end of its file")
    first_seen = next(i for i, (_, j) in enumerate(frames) if j is not None)  # no command before it
    assert report["frames"] == len(frames) and report["lost_frames"] == sum(j is None for _, j in frames)
    assert report["commands"] == len(frames) - first_seen
    assert list(report["angles_deg"]) == ["Tn", "j1", "j2", "j3"]
    session.close()


def test_a_bad_source_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x\n")
    for source, message in ((f"file:{bad}", f"{bad}:1: header: expected t,shoulder_x"),
                            ("webcam", "--source 'webcam': expected file:PATH, sim or mediapipe:MODEL[@CAMERA]"),
                            ("sim:fast", "--source 'sim:fast': expected"),
                            ("file:/none/skeleton.csv", "/none/skeleton.csv: No such file or directory")):
        r = subprocess.run([*SLEEVELINK, "skeleton", "--source", source], cwd=ROOT, capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 2, (source, r.stderr)
        assert r.stderr.startswith(f"sleevelink skeleton: {message}") and r.stderr.count("\n") == 1, r.stderr
