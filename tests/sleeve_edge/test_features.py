"""Each feature against values worked out by hand on a tiny window."""

import numpy as np
import pytest

from sleeve_edge import features as F

# one channel, 8 samples
X = np.array([1.0, -2.0, 3.0, -1.0, 0.0, 2.0, -3.0, 1.0])[:, None]


def test_std_mav_rms():
    # mean 1/8; values by hand: sum|x| = 13, sum x^2 = 29
    assert F.std(X)[0] == pytest.approx(np.sqrt(29 / 8 - (1 / 8) ** 2))
    assert F.mav(X)[0] == pytest.approx(13 / 8)
    assert F.rms(X)[0] == pytest.approx(np.sqrt(29 / 8))


def test_wl():
    # |-3| + 5 + 4 + 1 + 2 + 5 + 4 = 24
    assert F.wl(X)[0] == 24


def test_zc_counts_sign_changes_after_removing_the_mean():
    # x - 1/8: .875 -2.125 2.875 -1.125 -.125 1.875 -3.125 .875 -> changes at 1,2,3,5,6,7 = 6
    assert F.zc(X)[0] == 6


def test_ssc():
    # interior samples -2, 3, -1, 0, 2, -3: local extrema -2, 3, -1, 2, -3 (0 is on a slope) = 5
    assert F.ssc(X)[0] == 5


def test_mav1_weights_half_outside_the_middle():
    # N = 8: i = 1 -> 0.5 (i < 2), i = 2..6 -> 1, i = 7, 8 -> 0.5
    w = np.array([0.5, 1, 1, 1, 1, 1, 0.5, 0.5])
    assert F.mav1(X)[0] == pytest.approx((w * np.abs(X[:, 0])).sum() / 8)


def test_mav2_trapezoid():
    # i = 1: 4*1/8 = 0.5; i = 2..6: 1; i = 7: 4*(8-7)/8 = 0.5; i = 8: 0
    w = np.array([0.5, 1, 1, 1, 1, 1, 0.5, 0.0])
    assert F.mav2(X)[0] == pytest.approx((w * np.abs(X[:, 0])).sum() / 8)


def test_log_features():
    assert F.log_rms(X)[0] == pytest.approx(np.log(np.sqrt(29 / 8)), abs=1e-5)
    assert F.log_wl(X)[0] == pytest.approx(np.log(24 / 7), abs=1e-5)


def test_ar4_recovers_an_ar1_process():
    rng = np.random.default_rng(0)
    e = rng.standard_normal(20000)
    x = np.zeros_like(e)
    for i in range(1, len(x)):
        x[i] = 0.8 * x[i - 1] + e[i]
    a = F.ar4(x[:, None])
    assert a[0] == pytest.approx(0.8, abs=0.03)
    assert np.abs(a[1:]).max() < 0.05


def test_logcov_of_a_diagonal_covariance():
    # two independent channels with variances 4 and 1: log-diagonal (log 4, 0), off-diagonal 0
    rng = np.random.default_rng(1)
    x = rng.standard_normal((50000, 2)) * [2.0, 1.0]
    v = F.logcov(x)
    assert v[0] == pytest.approx(np.log(4.0), abs=0.05)
    assert v[1] == pytest.approx(0.0, abs=0.03)
    assert v[2] == pytest.approx(0.0, abs=0.05)


def test_batch_equals_single_and_shapes():
    rng = np.random.default_rng(2)
    w = rng.standard_normal((5, 40, 8))
    names = F.resolve("logtd")
    batch = F.extract(w, names)
    assert batch.shape == (5, 8 * 4 + 8 * 4)
    np.testing.assert_allclose(batch[3], F.extract(w[3], names))


def test_resolve_rejects_unknown_names():
    with pytest.raises(ValueError, match="unknown bogus"):
        F.resolve("mav,bogus")
    assert F.resolve("hudgins") == ("mav", "zc", "ssc", "wl")
