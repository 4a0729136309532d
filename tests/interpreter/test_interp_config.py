"""Command-set files: the shipped ones load; a broken one names file, line and field."""

import subprocess
import sys

import numpy as np
import pytest

from interpreter.config import DEFAULT_FILE, ConfigError, load_config
from protocol.messages import ImuSample, decode, encode
from protocol.schema import ProtocolError

SHIPPED = DEFAULT_FILE.read_text()


def broken(tmp_path, old, new):
    assert old in SHIPPED
    text = SHIPPED.replace(old, new, 1)
    path = tmp_path / "sets.yaml"
    path.write_text(text)
    line = text[: text.index(new)].count("\n") + 1 if new else 0
    return path, line


def test_shipped_sets_load():
    cfg = load_config()
    assert set(cfg.sets) == {"rover1", "rover2", "arm1", "hand1", "arm1_fsm", "arm1_grasp", "hand1_grasp"}
    assert cfg.sets["rover2"].rules == cfg.sets["rover1"].rules and cfg.sets["rover2"].robot == "rover2"
    fsm = cfg.sets["arm1_fsm"].fsm
    assert (fsm.dp0_m, fsm.theta0_rad, fsm.rate_hz, fsm.cue_s) == (0.0004, 0.0016, 50.0, 0.5)
    assert np.allclose(fsm.R_BC @ fsm.R_BC.T, np.eye(3))
    assert cfg.robots["arm1"].shoulder == (-0.8, 0.0, 1.4)


def test_unknown_gesture_names_file_line_and_field(tmp_path):
    path, line = broken(tmp_path, "{gesture: supination, type: SP, command: u_turn}",
                        "{gesture: salute, type: SP, command: u_turn}")
    with pytest.raises(ConfigError) as e:
        load_config(path)
    assert str(e.value).startswith(f"{path}:{line}: sets.rover1.rules[7].gesture: gesture 'salute' "
                                   "is not in vocabulary biosleeve16")


@pytest.mark.parametrize("old,new,message", [
    ("{gesture: tripod, type: SP, command: dance}", "{gesture: tripod, type: SP, comand: dance}",
     "sets.rover1.rules[9].comand: unknown field"),
    ("{gesture: supination, type: SP, command: scan}", "{gesture: supination, type: VJ, command: forward, speed: [0, 1]}",
     "sets.arm1.rules[4].type: VJ drives a rover; robot arm1 is a arm"),
    ("{gesture: fist, type: VJ, command: forward, speed: [0.1, 1.0]}",
     "{gesture: fist, type: VJ, command: forward, speed: [1.0, 0.1]}",
     "sets.rover1.rules[0].speed: expected [v_min, v_max]"),
    ("R_BC: [[0, 1, 0], [0, 0, 1], [1, 0, 0]]", "R_BC: [[0, 1, 0], [0, 0, 1], [0, 1, 0]]",
     "sets.arm1_fsm.fsm.R_BC: not a rotation matrix"),
    ("    robot: rover2\n    like: rover1", "    robot: rover9\n    like: rover1",
     "sets.rover2.robot: no robot 'rover9'"),
    ("    tripod: arm1_fsm", "    tripod: arm9_fsm", "select.gestures.tripod: no command set 'arm9_fsm'"),
    ("  debounce_windows: 3 ", "  debounce_windows: 0 ", "safety.debounce_windows: 0 out of range [1, 100]"),
    ("        G12: pinch", "        G12: fist", "sets.arm1_fsm.fsm.gestures.G12: gesture 'fist' already plays G5"),
])
def test_config_errors_are_clear(tmp_path, old, new, message):
    path, line = broken(tmp_path, old, new)
    with pytest.raises(ConfigError) as e:
        load_config(path)
    assert f"{path}:" in str(e.value) and message in str(e.value)


def test_yaml_syntax_error_names_the_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("vocabulary: biosleeve16\nrobots:\n  rover1: {kind: rover\n")
    with pytest.raises(ConfigError, match=rf"{path}:\d+: not valid YAML"):
        load_config(path)


def test_cli_rejects_a_bad_file_without_a_traceback(tmp_path):
    path, _ = broken(tmp_path, "{gesture: supination, type: SP, command: u_turn}",
                     "{gesture: supination, type: SP, command: moonwalk}")
    r = subprocess.run([sys.executable, "-m", "sleevelink.cli", "interpreter", "--command-sets", str(path)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "sets.rover1.rules[7].command: 'moonwalk' is not one of u_turn" in r.stderr


def test_a_nan_angle_on_the_wire_is_refused_by_name():
    wire = ImuSample(t_ns=1, forearm=(0.0, float("nan"), 0.0))
    with pytest.raises(ProtocolError, match=r"imu.forearm\[1\]: nan is not finite"):
        decode(encode(wire))


def test_cli_check_prints_the_sets():
    r = subprocess.run([sys.executable, "-m", "sleevelink.cli", "interpreter", "--check", "--robot", "arm1=arm7"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "  arm1_fsm: robot arm7 (arm), fsm, selected by pitch > 60 + tripod" in r.stdout
    assert "  rover2: robot rover2 (rover), 11 rules, selected by pitch > 60 + pinch" in r.stdout
