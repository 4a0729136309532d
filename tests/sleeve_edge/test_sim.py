import numpy as np
import pytest

from protocol.messages import EmgBlock
from sleeve_edge.calibration import calibrate
from sleeve_edge.core import EdgeCore
from sleeve_edge.settings import DEFAULTS
from sleeve_edge.sources import script as scripts
from sleeve_edge.sources.script import ScriptSegment
from sleeve_edge.sources.sim import Nuisances, SimSleeve

SIX = [0, 1, 2, 6, 9, 14]  # rest, fist, open_hand, point, wrist_extension, wrist_flexion
Z = (0.0, 0.0, 0.0)


def session(gestures, hold_s=6.0, seed=0):
    """Calibration (6 s per gesture) then a held-out pass in another order, later in time."""
    sim = SimSleeve(16, seed=seed)
    cal = [ScriptSegment(g, hold_s, (0.3, 1.0), Z, Z) for g in gestures]
    rng = np.random.default_rng(seed + 1)
    test = [ScriptSegment(int(g), hold_s, tuple(rng.uniform(0.3, 1.0, 2)), Z, Z) for g in rng.permutation(gestures)]
    sim.play(cal + test)
    parts = []
    for seg in cal + test:
        x, labels, _ = sim.read(int(seg.duration_s * 1000))
        assert (labels == seg.gesture).all()
        parts.append((x, seg.gesture))
    return parts[:len(cal)], parts[len(cal):]


def test_six_gesture_subset_is_at_least_99_percent():
    from sleeve_edge.sim_eval import SIX as subset
    from sleeve_edge.sim_eval import held_out_accuracy

    assert subset == tuple(SIX)
    assert held_out_accuracy(subset, DEFAULTS) >= 0.99


def test_calibration_report():
    cal, _ = session(SIX, hold_s=3.0)
    names = scripts.default_script().vocabulary.names
    model = calibrate(cal, 1000.0, names, DEFAULTS)
    assert model.report["cv_accuracy"] >= 0.95
    assert set(model.report["rho_range"]) == {names[g] for g in SIX}
    assert np.array(model.report["confusion"]).shape == (6, 6)
    lo, hi = model.report["rho_range"]["fist"]
    assert 0 < lo < hi


def test_without_nuisances_rest_is_quiet_and_gestures_are_not():
    sim = SimSleeve(16, nuisances=Nuisances.off())
    sim.play([ScriptSegment(0, 1.0, (0.5, 0.5), Z, Z), ScriptSegment(1, 1.0, (1.0, 1.0), Z, Z)])
    x, labels, imu = sim.read(2000)
    assert x.shape == (2000, 16) and len(imu) == 200
    assert x[200:1000].std() * 5 < x[1200:].std()


def test_core_streams_decisions_with_window_end_times():
    cal, test = session([0, 1], hold_s=3.0)
    names = scripts.default_script().vocabulary.names
    core = EdgeCore(calibrate(cal, 1000.0, names, DEFAULTS))
    x, g = test[0]
    out = []
    for i in range(0, 1000, 10):
        out += core.step(EmgBlock(t_ns=10**9 + i * 10**6, fs=1000.0, samples=x[i:i + 10], label=g))
    # 240 ms window every 25 ms; windows starting in the filter's first 100 ms are skipped, so the
    # first decision is the window starting at 100 ms, ending at sample 339 (t = 1 s + 339 ms)
    assert out[0].t_ns == 10**9 + 339 * 10**6
    assert [d.t_ns - out[0].t_ns for d in out[:3]] == [0, 25 * 10**6, 50 * 10**6]
    assert len(out) == (1000 - 240) // 25 + 1 - 100 // 25
    assert all(d.label == g for d in out)
    # the first windows still hold the previous gesture's decay; after that every decision is right
    assert all(d.class_index == g for d in out[4:])
    assert all(0.0 <= d.rho_norm <= 1.0 and d.window_ms == 240.0 for d in out)


def test_script_errors_name_the_field(tmp_path):
    bad = tmp_path / "s.yaml"
    bad.write_text("timeline:\n  - {gesture: point, duration_s: 1, forearm: [0, 95, 0]}\n")
    with pytest.raises(scripts.ScriptError, match=r"s.yaml:2: timeline\[0\].forearm\[1\]: 95 out of range \[-90.0, 90.0\]"):
        scripts.load(bad)
    bad.write_text("timeline:\n  - {gesture: wave, duration_s: 1}\n")
    with pytest.raises(scripts.ScriptError, match="'wave' is not in vocabulary"):
        scripts.load(bad)
    bad.write_text("timeline: [\n")
    with pytest.raises(scripts.ScriptError, match="not valid YAML"):
        scripts.load(bad)


def test_script_carries_fields_over_and_ramps():
    s = scripts.parse({"calibration": {"seconds_per_gesture": 2, "gestures": ["rest", "fist"]},
                       "timeline": [{"gesture": "rest", "duration_s": 1, "force": 0.5, "forearm": [0, 10, 0]},
                                    {"gesture": "fist", "duration_s": 2, "force": [0.2, 0.9]},
                                    {"duration_s": 1}]})
    assert s.timeline[1].forearm == (0.0, 10.0, 0.0) and s.timeline[1].force == (0.2, 0.9)
    assert s.timeline[2].gesture == 1 and s.timeline[2].force == (0.9, 0.9)
    assert [c.gesture for c in s.calibration_timeline()] == [0, 1]


def test_sim_source_blocks_keep_their_length_labels_and_imu_through_chunked_reads():
    from sleeve_edge.sources.live import CHUNK_BLOCKS, SimSource

    script = scripts.parse({"timeline": [{"gesture": "rest", "duration_s": 0.0123, "forearm": [0, 10, 0]},
                                         {"gesture": "fist", "duration_s": 0.2}]})
    src = SimSource(script, fs=1000.0, n_channels=8, block_ms=5.0, loop=False)
    blocks = list(src.blocks())
    # the timeline's 212.3 ms in whole 5 ms blocks, read CHUNK_BLOCKS at a time and handed out one by one
    assert CHUNK_BLOCKS > 1 and len(blocks) == 43 and all(b.samples.shape == (5, 8) for b in blocks)
    fist = script.vocabulary.index("fist")
    assert [b.label for b in blocks[:2]] == [0, 0] and blocks[2].label == fist and blocks[-1].label == fist
    offsets = [off for b in blocks for off, _fa, _ua in b.imu]
    assert all(0 <= off < 5 for off in offsets)
    assert len(offsets) == 22  # 100 Hz over 215 ms of samples: one IMU sample every 10 ms, none lost or doubled
    assert [i for i, b in enumerate(blocks) if b.imu] == list(range(0, 43, 2))
