"""Seed 001's MAV2 onset and fuzzy latch; seed 004's stabilisation filter."""

import numpy as np
import pytest

from interpreter.config import Channel, GraspConfig, load_config
from interpreter.core import Interpreter
from interpreter.grasp import RULES, GraspController, fuzzy_position, grasp_channels, normalise, rms
from interpreter.stabilise import Stabiliser
from protocol.emg_levels import levels as recording_levels
from protocol.emg_levels import mav2
from protocol.messages import EmgBlock
from tests.interpreter.interp_stream import T0, commands


def test_mav2_rms_and_normalisation_by_hand():
    # N = 8: w = 4i/N for i < 2, 1 for 2 <= i <= 6, 4(N - i)/N after: 0.5, 1, 1, 1, 1, 1, 0.5, 0
    assert mav2(np.ones(8)) == pytest.approx(6 / 8)
    assert mav2(-2 * np.ones(8)) == pytest.approx(12 / 8)       # absolute value
    assert rms(np.array([3.0, 4.0])) == pytest.approx(np.sqrt(12.5))
    assert normalise(0.25, 0.0, 0.5) == pytest.approx(5.0)      # eq. 24 onto 0..10
    assert normalise(0.1, 0.1, 0.3) == 0.0 and normalise(0.9, 0.1, 0.3) == 10.0


def test_calibration_levels_are_the_median_mav2_of_offset_removed_windows():
    fs = 1000.0  # 200 ms windows of 200 samples
    a = np.zeros((600, 2))
    a[:, 0] = np.tile([1.0, -1.0], 300)          # |x| = 1 after the (zero) offset: MAV2 = weights' mean
    a[:, 1] = 5.0                                 # a pure offset carries no force
    a[400:, 0] *= 3.0                             # the third window is louder: the median ignores it
    w = mav2(np.ones(200))
    assert recording_levels([a, a[:150]], fs) == pytest.approx([w, 0.0])  # the 150-sample one adds none
    with pytest.raises(ValueError, match="no recording of at least one 200 ms window"):
        recording_levels([a[:150]], fs)


def test_fuzzy_rule_base_and_latch():
    assert RULES.size == 175                                   # 5 x 5 x 7, seed 001
    assert fuzzy_position(0.0, 0.0, 0.0) == pytest.approx(0.0)  # relaxed and open: stays open
    pos = 0.0
    for _ in range(5):
        pos = fuzzy_position(8.0, 0.5, pos)                    # a strong squeeze closes
    squeezed = pos
    assert squeezed > 0.85
    for _ in range(100):
        pos = fuzzy_position(0.3, 0.3, pos)                    # EMG relaxes in the hold phase
    assert pos >= squeezed - 0.01                              # the last-state input latches it
    assert fuzzy_position(0.2, 8.0, pos) == pytest.approx(0.0)  # extensor dominates: open


def _emg(fs, ms, flex_amp, ext_amp, t0, channels=16):
    n = int(fs * ms / 1000)
    t = np.arange(n) / fs
    x = np.zeros((n, channels), np.float32)
    x[:, 0] = flex_amp * np.sin(2 * np.pi * 80 * t)
    x[:, 8] = ext_amp * np.sin(2 * np.pi * 95 * t)
    return EmgBlock(t_ns=t0, fs=fs, samples=x)


def _positions(g, phases, fs=1000.0):
    t, out = T0, []
    for ms, flex, ext in phases:
        for _ in range(ms // 50):  # 50-sample blocks, as the sleeve streams them
            b = _emg(fs, 50, flex, ext, t)
            out.append([p for _t, p in g.feed(b.samples, b.fs, b.t_ns)])
            t += 50_000_000
    return out


def test_grasp_onset_latch_and_release_over_emg_windows():
    g = GraspController(GraspConfig(target="fingers", flexor=Channel(channel=0, min=0.0, max=0.5),
                                    extensor=Channel(channel=8, min=0.0, max=0.5)))
    steps = _positions(g, [(500, 0.01, 0.01), (500, 0.4, 0.01), (1000, 0.01, 0.01), (400, 0.01, 0.4)])
    flat = [p for s in steps for p in s]
    assert len(flat) == 2400 // 50 - 3        # one per 50 ms step once the 200 ms window is full
    rest, squeeze, hold, release = flat[:7], flat[7:17], flat[17:37], flat[37:]
    assert max(rest) == 0.0                   # no onset: the gripper stays open
    assert squeeze[0] == 0.0 and squeeze[-1] > 0.6   # MAV2 onset once the window fills with the squeeze
    assert min(hold) >= squeeze[-1] - 0.02    # latched while the EMG relaxes
    assert release[-1] == 0.0 and not g.launched


def levels(flexor=0, extensor=8, rest=0.01, high=0.5, channels=16):
    """A sleeve calibration's emg_levels: every channel at ``rest`` but the flexor in the fist
    and the extensor in the wrist extension."""
    out = {g: [rest] * channels for g in ("rest", "fist", "wrist_extension")}
    out["fist"][flexor] = high
    out["wrist_extension"][extensor] = high
    return out


def test_grasp_channels_from_calibration_levels_and_what_stops_them():
    cal = grasp_channels(levels(3, 12), "rest", "fist", "wrist_extension")
    assert cal == {"flexor": {"channel": 3, "min": 0.01, "max": 0.5}, "extensor": {"channel": 12, "min": 0.01, "max": 0.5}}
    with pytest.raises(ValueError, match="no wrist_extension recording"):
        grasp_channels({"rest": [0.0], "fist": [1.0]}, "rest", "fist", "wrist_extension")
    flat = {g: [0.1] * 4 for g in ("rest", "fist", "wrist_extension")}
    with pytest.raises(ValueError, match="no channel rises above rest"):
        grasp_channels(flat, "rest", "fist", "wrist_extension")
    for bad, why in (({**flat, "fist": ["loud"] * 4}, "lists of numbers"), ({**flat, "fist": [0.1] * 3}, "one number per"),
                     ({**flat, "fist": [float("nan")] * 4}, "not finite"), ({**flat, "fist": {"a": 1}}, "lists of numbers")):
        with pytest.raises(ValueError, match=why):
            grasp_channels(bad, "rest", "fist", "wrist_extension")


def test_hand_grasp_set_waits_for_the_sleeve_calibration_then_sends_finger_closures():
    core = Interpreter(load_config())
    core.set_name = "hand1_grasp"
    core._enter_set()
    def grasp_status():
        return core.status()["grasp"]

    assert core.grasp is None
    assert grasp_status()["sets"]["hand1_grasp"] == {"waiting": "no calibration report from sleeve s1 yet"}
    assert commands(core.step(_emg(1000.0, 50, 0.4, 0.01, T0))) == []  # no channels: no grasp command
    core.calibrated({"model_id": "m0"})  # a report without levels is named, and changes nothing
    assert core.grasp is None and core.counts["calibration_without_levels"] == 1
    core.calibrated({"model_id": "m1", "emg_levels": {"rest": [0.0] * 16}})
    assert core.grasp is None and "no fist, wrist_extension recording" in grasp_status()["sets"]["hand1_grasp"]["waiting"]
    core.calibrated({"model_id": "m2", "emg_levels": levels(rest=0.0)})
    status = grasp_status()
    assert status["calibration"] == "m2" and set(status["sets"]) == {"arm1_grasp", "hand1_grasp"}
    assert status["sets"]["hand1_grasp"] == {"flexor": {"channel": 0, "min": 0.0, "max": 0.5},
                                             "extensor": {"channel": 8, "min": 0.0, "max": 0.5}}
    outs = []
    t = T0
    for flex in [0.01] * 4 + [0.4] * 8:
        outs += core.step(_emg(1000.0, 50, flex, 0.01, t))
        t += 50_000_000
    cmds = commands(outs)
    assert {c[:3] for c in cmds} == {("hand1", "MM", "fingers")}
    last = cmds[-1][3]["closure"]
    assert len(set(last)) == 1 and last[0] > 0.6
    bad = core.step(EmgBlock(t_ns=t, fs=1000.0, samples=np.zeros((10, 4), np.float32)))
    assert commands(bad) == [] and "reads channel 8" in core.last_error


def test_stabilisation_mean_rate_limit_deadband_clamp_and_hold():
    s = Stabiliser(3, 0.03, 0.005, (-1, -1, -1), (1, 1, 1))
    ms = 1_000_000
    def v(x):
        return np.array([x, 0.0, 0.0])
    assert s.step(v(0.0), 0)[0] == 0.0
    assert s.step(v(0.03), 10 * ms) is None                               # 10 ms < 30 ms: wait
    assert s.step(v(0.06), 40 * ms)[0] == pytest.approx(0.03)             # mean of 0, 0.03, 0.06
    assert s.step(v(0.062), 80 * ms)[0] == pytest.approx(0.152 / 3)
    assert s.step(v(0.06), 120 * ms)[0] == pytest.approx(0.182 / 3)
    assert s.step(v(0.061), 160 * ms)[0] == pytest.approx(0.182 / 3)      # moved 0.3 mm < 5 mm deadband
    assert s.step(None, 200 * ms)[0] == pytest.approx(0.182 / 3)          # lost input: hold last valid
    assert s.step(v(float("nan")), 240 * ms)[0] == pytest.approx(0.182 / 3)
    for k in range(3):
        out = s.step(v(5.0), (280 + 40 * k) * ms)
    assert out[0] == 1.0                                                   # workspace clamp
