import json

import numpy as np
import pytest

from sleeve_edge import model_store
from sleeve_edge.force import ForceRange, rho
from sleeve_edge.pitch import PitchBins
from sleeve_edge.settings import DEFAULTS, PRESETS, Settings
from sleeve_edge.training import train


def parts(seed=0):
    rng = np.random.default_rng(seed)
    return [(rng.standard_normal((600, 4)) * (1 + 3 * (np.arange(4) == c)), c) for c in range(3)]


@pytest.mark.parametrize("clf", ["svm", "lda", "l1"])
def test_round_trip_gives_identical_decisions(tmp_path, clf):
    s = DEFAULTS.with_(classifier=clf)
    m = train(parts(), 200.0, 4, ("rest", "a", "b"), s, "m1")
    model_store.save(m, tmp_path / "s1")
    back = model_store.load(tmp_path / "s1")
    assert back.settings == s and back.fs == 200.0 and back.class_names == ("rest", "a", "b")
    rng = np.random.default_rng(4)
    test = rng.standard_normal((10, 48, 4))
    from sleeve_edge.features import extract
    f = extract(test, s.features)
    np.testing.assert_array_equal(m.classifier.predict(f)[0], back.classifier.predict(f)[0])
    np.testing.assert_allclose(back.force.rho_max, m.force.rho_max)
    # the arrays file must load without pickle
    with np.load(tmp_path / "s1.npz", allow_pickle=False) as z:
        assert all(z[k].dtype != object for k in z.files)


def test_load_rejects_other_formats_and_versions(tmp_path):
    m = train(parts(), 200.0, 4, ("rest", "a", "b"), DEFAULTS, "m1")
    meta = model_store.save(m, tmp_path / "s1")
    doc = json.loads(meta.read_text())
    doc["version"] = 99
    meta.write_text(json.dumps(doc))
    with pytest.raises(model_store.ModelError, match="version 99"):
        model_store.load(tmp_path / "s1")
    meta.write_text("{not json")
    with pytest.raises(model_store.ModelError, match="not JSON"):
        model_store.load(tmp_path / "s1")
    with pytest.raises(model_store.ModelError, match="cannot read"):
        model_store.load(tmp_path / "absent")


def test_settings_round_trip_and_delay():
    s = Settings(window_ms=200, step_ms=50, vote=3)
    assert Settings.from_dict(json.loads(json.dumps(s.to_dict()))) == s
    assert s.delay_ms(0.5) == pytest.approx(100 + 50 + 0.5)
    assert DEFAULTS.delay_ms(1.0) <= 125.0


def test_force_range_is_seed000_eq1_normalised():
    f = ForceRange.fit(np.array([1.0, 3.0, 2.0, 10.0, 20.0]), np.array([0, 0, 0, 1, 1]))
    assert f.normalise(2.0, 0) == pytest.approx(0.5)
    assert f.normalise(0.5, 0) == 0.0 and f.normalise(9.0, 0) == 1.0
    assert f.normalise(15.0, 1) == pytest.approx(0.5)
    assert f.range_of(1) == (10.0, 20.0) and f.range_of(7) == (0.0, 0.0)


def test_rho_is_the_norm_of_the_per_channel_std():
    # channel stds 3 and 4 (alternating +-3, +-4 about any offset) -> rho = 5
    w = np.stack([np.tile([3.0, -3.0], 50) + 7.0, np.tile([-4.0, 4.0], 50)], axis=1)
    assert rho(w)[0] == pytest.approx(5.0)
    assert rho(np.stack([w, 2 * w]))[1] == pytest.approx(10.0)  # twice the force, twice rho


def test_pitch_bins():
    b = PitchBins(3)
    assert [b(-80), b(0), b(89)] == [0, 1, 2]
    assert PitchBins(0)(10.0) == -1 and b(None) == -1


@pytest.mark.parametrize("preset", PRESETS)
def test_a_stored_model_of_any_preset_is_the_agents_own(tmp_path, preset):
    """A model calibrated with any of the agent's presets (DEFAULTS, ONE_SHOT, RETURNING) loads again
    after a restart; one with settings of its own is refused, and the agent recalibrates."""
    from types import SimpleNamespace

    from sleeve_edge.agent import compatible

    source = SimpleNamespace(n_channels=4, fs=200.0, class_names=("rest", "a", "b"))
    m = train(parts(), 200.0, 4, ("rest", "a", "b"), preset, "m1")
    model_store.save(m, tmp_path / "s1")
    assert compatible(model_store.load(tmp_path / "s1"), source)
    other = train(parts(), 200.0, 4, ("rest", "a", "b"), preset.with_(window_ms=200.0), "m2")
    assert not compatible(other, source)
