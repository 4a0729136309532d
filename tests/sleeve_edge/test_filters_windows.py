import numpy as np
import pytest

from sleeve_edge.filters import FilterSettings, StreamingFilter, design, filter_offline
from sleeve_edge.windows import Windower, to_samples, windows


@pytest.mark.parametrize("fs", [1000.0, 200.0])
def test_streamed_equals_offline(fs):
    rng = np.random.default_rng(0)
    x = rng.standard_normal((3001, 3))
    f = StreamingFilter(fs, 3)
    sizes = rng.integers(1, 97, size=200)
    out, a = [], 0
    for n in sizes:
        out.append(f(x[a:a + n]))
        a += n
        if a >= len(x):
            break
    out.append(f(x[a:]))
    np.testing.assert_allclose(np.concatenate(out), filter_offline(x, fs), rtol=0, atol=1e-12)


def test_band_is_clipped_below_nyquist_and_notch_removes_hum():
    fs = 200.0
    sos = design(fs, FilterSettings())
    assert sos is not None  # 20-450 Hz became 20-95 Hz
    t = np.arange(4000) / fs
    hum = np.sin(2 * np.pi * 50 * t)[:, None]
    y = filter_offline(hum, fs, FilterSettings(band_hz=None, notch_hz=50.0))
    assert np.abs(y[2000:]).max() < 0.05
    with pytest.raises(ValueError, match="below Nyquist"):
        design(100.0, FilterSettings(band_hz=(60.0, 450.0)))


def test_windower_streams_the_offline_windows():
    x = np.arange(100.0).reshape(50, 2)
    off = windows(x, 10, 3)
    w = Windower(10, 3, 2)
    got = []
    for a in range(0, 50, 7):
        got.extend(w.push(x[a:a + 7]))
    assert [last for last, _ in got] == list(range(9, 50, 3))
    np.testing.assert_array_equal(np.stack([win for _, win in got]), off)


def test_windower_with_step_longer_than_window():
    x = np.arange(60.0)[:, None]
    w = Windower(4, 10, 1)
    got = w.push(x[:25]) + w.push(x[25:])
    assert [int(win[0, 0]) for _, win in got] == [0, 10, 20, 30, 40, 50]


def test_to_samples():
    assert to_samples(240, 200) == 48
    assert to_samples(25, 1000) == 25
