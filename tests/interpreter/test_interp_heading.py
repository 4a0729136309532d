"""Heading re-zero: pointing at the selected robot measures the IMU's yaw drift and removes it."""

import math

import pytest

from interpreter.config import load_config
from interpreter.core import Interpreter
from protocol.messages import RobotState
from tests.interpreter.interp_stream import T0, commands, feedback, run, seg, stream

CFG = load_config()
ROVER_AT = (3.0, 2.0)                                  # rover1's reported position in the field
BEARING = math.degrees(math.atan2(2.0 - 0.0, 3.0 - (-2.0)))   # from the shoulder (-2, 0, 1.4): 21.80 deg


def rover_state(t_ns: int) -> RobotState:
    return RobotState(t_ns=t_ns, kind="rover", pose=(*ROVER_AT, 0.0, 0.0, 0.0, 0.0), mode="idle")


def test_rezero_measures_the_drift_and_corrects_pointing():
    core = Interpreter(CFG)
    core.step(rover_state(T0), "rover1")
    drift = 7.0
    outs = run(core, stream([seg("index_flex", 400, forearm=(0, -20, BEARING + drift)), seg("rest", 100)]))
    assert commands(outs) == []                        # re-zeroing commands no robot
    h = core.status()["heading"]
    assert h["rezeros"] == 1 and h["yaw_bias_deg"] == pytest.approx(drift, abs=1e-6)
    assert h["last"]["expected_yaw_deg"] == pytest.approx(BEARING, abs=1e-3)
    assert h["last"]["correction_deg"] == pytest.approx(drift, abs=1e-3)
    cues = feedback(outs)
    assert [c.cue for c in cues] == ["vibration"] and "yaw bias +7.0 deg" in cues[0].text
    states = [m for (k, _t), m in outs if k == "state"]
    assert states[-1].last_command["name"] == "rezero_heading"   # published: the fleet sees it
    # pointing with the same drift now lands where the operator really points (seed 000 eqs. on PG)
    pitch = -math.degrees(math.atan2(1.4, math.dist((-2.0, 0.0), ROVER_AT)))
    outs = run(core, stream([seg("point", 300, forearm=(0, pitch, BEARING + drift))], t0=T0 + 600_000_000))
    goal = [c for c in commands(outs) if c[2] == "goal"][0][3]["position"]
    assert goal[:2] == pytest.approx(ROVER_AT, abs=0.05)


def test_a_second_rezero_reports_the_drift_rate():
    core = Interpreter(CFG)
    core.step(rover_state(T0), "rover1")
    run(core, stream([seg("index_flex", 400, forearm=(0, -20, BEARING + 1.0)), seg("rest", 100)]))
    t1 = T0 + 60_000_000_000                           # a minute later the yaw has drifted 3 deg more
    core.step(rover_state(t1), "rover1")
    run(core, stream([seg("index_flex", 400, forearm=(0, -20, BEARING + 4.0)), seg("rest", 100)], t0=t1))
    last = core.status()["heading"]["last"]
    assert last["correction_deg"] == pytest.approx(3.0, abs=1e-3)
    assert last["drift_deg_per_min"] == pytest.approx(3.0, abs=0.01)


def test_rezero_needs_a_robot_pose_and_is_not_taken_where_the_gesture_means_something_else():
    core = Interpreter(CFG)
    outs = run(core, stream([seg("index_flex", 400, forearm=(0, -20, 10.0))]))
    assert "no pose from rover1" in feedback(outs)[0].text and core.status()["counts"]["rezero_refused"] == 1
    core = Interpreter(CFG)
    core.set_name = "hand1"                            # index_flex closes finger 1 there
    core._enter_set()
    cmds = commands(run(core, stream([seg("index_flex", 200)])))
    assert cmds and all(c[2] == "fingers" for c in cmds) and core.status()["heading"]["rezeros"] == 0
