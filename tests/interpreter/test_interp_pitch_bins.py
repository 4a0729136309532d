"""Seed 000 §III pitch bins: computed on the sleeve, named in command sets, multiplying the vocabulary."""

from pathlib import Path

import pytest

from interpreter.config import ConfigError, load_config
from interpreter.core import Interpreter
from sleeve_edge.pitch import PitchBins, parse_edges
from tests.interpreter.interp_stream import commands, run, seg, stream

CFG = load_config()


def test_sleeve_edges_split_as_seed_000_c15():
    """{c15, theta > -60} vs {c15, theta <= -60}: edges [-60], bin 0 at or below, bin 1 above."""
    b = PitchBins(edges=(-60.0,))
    assert [b(-89.0), b(-60.0), b(-59.9), b(0.0), b(89.0)] == [0, 0, 1, 1, 1]
    assert b(None) == -1 and b.n_bins == 2
    five = PitchBins(5)                      # "five angle bins increase the gestures five-fold"
    assert [five(a) for a in (-80, -40, 0, 40, 80)] == [0, 1, 2, 3, 4]
    assert parse_edges("-60,0") == (-60.0, 0.0)
    for bad in ("0,-60", "-95", "x"):
        with pytest.raises(ValueError, match="--pitch-edges"):
            parse_edges(bad)


def test_one_gesture_gives_a_command_per_bin():
    """rover1's wrist_flexion: bin level -> VJ left (continuous), bin down -> SP turn_left_90 (once)."""
    core = Interpreter(CFG)
    cmds = commands(run(core, stream([seg("wrist_flexion", 300, forearm=(0, -30, 0)),
                                      seg("rest", 100, forearm=(0, -75, 0)),
                                      seg("wrist_flexion", 300, forearm=(0, -75, 0))])))
    kinds = [(c[1], c[2]) for c in cmds]
    assert kinds[:6] == [("VJ", "drive")] * 6 and all(c[3]["angular"] > 0 for c in cmds[:6])
    assert ("SP", "turn_left_90") in kinds and kinds.count(("SP", "turn_left_90")) == 1
    assert ("SP", "turn_left_90") not in kinds[:6]


def test_bins_come_from_the_sleeve_not_from_the_interpreters_imu():
    """The rule reads GestureDecision.pitch_bin: a decision in bin down turns by SP even with the
    interpreter's IMU level; the disagreement is counted, and no bin at all is named in status."""
    core = Interpreter(CFG)
    cmds = commands(run(core, stream([seg("wrist_flexion", 300, forearm=(0, -20, 0), pitch_bin=0)])))
    assert [(c[1], c[2]) for c in cmds] == [("SP", "turn_left_90")]
    assert core.status()["counts"]["pitch_bin_mismatch"] == 6
    core = Interpreter(CFG)
    assert commands(run(core, stream([seg("wrist_flexion", 300, pitch_bin=-1)]))) == []
    assert core.status()["counts"]["no_pitch_bin"] == 6
    assert "--pitch-edges -60" in core.status()["interpreter_error"]


def _variant(tmp_path: Path, old: str, new: str) -> Path:
    src = Path(CFG.path).read_text()
    assert old in src
    out = tmp_path / "bins.yaml"
    out.write_text(src.replace(old, new))
    return out


@pytest.mark.parametrize("old,new,error", [
    ("  names: [down, level]\n", "  names: [down, level, up]\n", r"bins.yaml:\d+: pitch_bins.names: expected 2 different names"),
    ("  edges: [-60]\n", "  edges: [10, -60]\n", r"bins.yaml:\d+: pitch_bins.edges: expected increasing"),
    ("pitch_bin: level, type: VJ, command: left", "pitch_bin: flat, type: VJ, command: left",
     r"bins.yaml:\d+: .*pitch_bin: 'flat' is not one of down, level"),
    ("pitch_bin: down, type: SP, command: turn_left_90", "pitch_bin: level, type: SP, command: turn_left_90",
     r"map 'wrist_flexion' under the same pitch condition"),
])
def test_bad_pitch_bins_name_file_line_and_field(tmp_path, old, new, error):
    with pytest.raises(ConfigError, match=error):
        load_config(_variant(tmp_path, old, new))


def test_a_rule_naming_a_bin_needs_the_section(tmp_path):
    src = Path(CFG.path).read_text()
    start = src.index("pitch_bins:\n")
    end = src.index("  names: [down, level]\n") + len("  names: [down, level]\n")
    out = tmp_path / "nobins.yaml"
    out.write_text(src[:start] + src[end:])
    with pytest.raises(ConfigError, match=r"nobins.yaml:\d+: .*pitch_bin: no pitch_bins section"):
        load_config(out)
