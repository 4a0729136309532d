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
     "sets.arm1.rules[4].type: VJ rules send VJ drive: robot arm1 (kind arm) takes no VJ drive command"),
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
    ("      follow_arm: true", "      follow_arm: true\n      flexion: wave",
     "sets.arm1_grasp.grasp.flexion: gesture 'wave' is not in vocabulary biosleeve16"),
    ("      follow_arm: true", "      follow_arm: true\n      flexor: {channel: 3, min: 0.0, max: 0.5}",
     "sets.arm1_grasp.grasp.extensor: fixed channels need both flexor and extensor"),
    ("      follow_arm: true", "      follow_arm: true\n      flexor: {channel: 3, min: 0.0, max: 0.5}\n"
     "      extensor: {channel: 3, min: 0.0, max: 0.5}", "sets.arm1_grasp.grasp.extensor: flexor and extensor must be different"),
    ("      follow_arm: true", "      follow_arm: true\n      flexor: {channel: 3, min: 0.5, max: 0.5}\n"
     "      extensor: {channel: 4, min: 0.0, max: 0.5}", "sets.arm1_grasp.grasp.flexor.max: max 0.5 must be above min 0.5"),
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
    assert "sets.rover1.rules[7].command: robot rover1 (kind rover) takes no SP moonwalk command" in r.stderr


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


def test_the_shipped_robot_kinds_file_is_what_the_robots_declare():
    """The interpreter's table of the known kinds is `sleevelink robot --capabilities`, unedited."""
    from interpreter.robot_kinds import SHIPPED as KINDS_FILE
    from interpreter.robot_kinds import load_file
    from robot_agents.cli import capability_tables
    from robot_agents.registry import BUILT_IN, capabilities

    assert KINDS_FILE.read_text() == capability_tables(list(BUILT_IN))
    assert load_file(KINDS_FILE).tables == {k: capabilities(k) for k in BUILT_IN}


def test_rules_are_checked_against_the_robots_capabilities(tmp_path):
    cfg = load_config()
    rules = {(r.gesture, r.sends): r for r in cfg.sets["rover1"].rules}
    assert all(r.sends in cfg.robots["rover1"].capabilities for r in cfg.sets["rover1"].rules)
    pg = next(r for r in cfg.sets["arm1"].rules if r.ctype == "PG")
    assert pg.sends == ("PG", "pick") and not pg.continuous          # the arm points at objects
    assert next(r for r in cfg.sets["rover1"].rules if r.ctype == "PG").sends == ("PG", "goal")
    assert {r.sends: r.continuous for r in cfg.sets["hand1"].rules}[("MM", "fingers")] is True
    assert rules  # every rule resolved to a (ctype, name)
    path, line = broken(tmp_path, "{gesture: supination, type: SP, command: u_turn}",
                        "{gesture: supination, type: SP, command: u_turn, args: {direction: up}}")
    with pytest.raises(ConfigError, match=rf"{path}:{line}: sets.rover1.rules\[7\].args: "
                                          r"args.direction: 'up' is not one of left, right"):
        load_config(path)


KIND_TABLE = """\
kind: crane
commands:
  - {type: HOIST, name: lift, continuous: false, args: {height: {type: number, min: 0, max: 3}}}
"""


def test_a_command_set_brings_an_unknown_kind_with_its_table(tmp_path):
    (tmp_path / "crane.yaml").write_text(KIND_TABLE)
    sets = tmp_path / "sets.yaml"
    base = ("vocabulary: biosleeve16\nrobot_kinds: [crane.yaml]\nrobots:\n  c1: {kind: crane}\n"
            "select: {gestures: {}}\ninitial_set: c1\nsets:\n  c1:\n    robot: c1\n    rules:\n")
    sets.write_text(base + "      - {gesture: fist, type: HOIST, command: lift, args: {height: 1.5}}\n")
    cfg = load_config(sets)
    assert cfg.robots["c1"].capabilities.kind == "crane" and cfg.sets["c1"].rules[0].args == {"height": 1.5}
    sets.write_text(base + "      - {gesture: fist, type: HOIST, command: lift, args: {height: 9}}\n")
    with pytest.raises(ConfigError, match=rf"{sets}:11: sets.c1.rules\[0\].args: args.height: 9 out of range"):
        load_config(sets)
    sets.write_text(base.replace("robot_kinds: [crane.yaml]\n", ""))
    with pytest.raises(ConfigError, match=rf"{sets}:3: robots.c1.kind: no capability table for robot kind 'crane'"):
        load_config(sets)
    (tmp_path / "crane.yaml").write_text(KIND_TABLE.replace("type: number", "type: numbr"))
    sets.write_text(base + "      - {gesture: fist, type: HOIST, command: lift, args: {height: 1.5}}\n")
    with pytest.raises(ConfigError, match=r"crane.yaml:3: commands\[0\]: type 'numbr' is not one of number"):
        load_config(sets)
