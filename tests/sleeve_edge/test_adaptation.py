"""A returning user: alignment folded into the classifier, and the CLI's checks."""

import subprocess
import sys

import numpy as np
import pytest

from sleeve_edge import classifiers
from sleeve_edge.adaptation import CLASS_SHIFT, adapt, class_map, class_shift, fold_alignment, session_stats
from sleeve_edge.evaluation import score
from sleeve_edge.settings import DEFAULTS
from tests.conftest import ROOT


@pytest.mark.parametrize("name", ["svm", "lda", "l1"])
def test_folded_alignment_equals_aligning_the_rows(name):
    rng = np.random.default_rng(0)
    X = rng.normal(size=(200, 5)) * [1, 2, 3, 4, 5] + [10, -3, 0, 2, 7]
    y = (X[:, 0] + X[:, 1] > 7).astype(int)
    m, sd = session_stats(X)
    clf = classifiers.make(name).fit((X - m) / sd, y)
    want = clf.predict((X - m) / sd)[0]
    fold_alignment(clf, m, sd)
    assert (clf.predict(X)[0] == want).all()


def shifted_session(seed, gain, n=2000, fs=200.0):
    """Two classes of 8-channel noise; the second stronger on channels 0-3; every channel scaled by gain."""
    rng = np.random.default_rng(seed)
    rest = rng.normal(0, 1, (n, 8)) * gain
    act = rng.normal(0, 1, (n, 8)) * np.r_[[4.0] * 4, [1.0] * 4] * gain
    return [(rest, 0), (act, 1)]


def test_alignment_takes_out_an_electrode_shift():
    # earlier sessions at unit gain; the new one with every channel 3x louder: pooled training
    # sees "louder = class 1", the aligned model sees the shift removed
    earlier = [shifted_session(1, 1.0), shifted_session(2, 1.0)]
    new = [(x[:300], c) for x, c in shifted_session(3, 3.0)]
    test = shifted_session(4, 3.0)
    s = DEFAULTS.with_(features=("log_rms",), classifier="lda")
    acc = {}
    for method in ("aligned", "pooled"):
        model = adapt(earlier, new, 200.0, 8, ("rest", "fist"), s, method)
        c, t = score(model, test)
        acc[method] = c / t
    assert acc["aligned"] > 0.95 and acc["aligned"] >= acc["pooled"]


def test_adapt_reps_needs_cross_session():
    r = subprocess.run([sys.executable, "-m", "sleevelink.cli", "dataset", "eval", str(ROOT / "tests" / "data" /
                        "myo-sample"), "--adapt-reps", "1"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "--adapt-reps: only with --protocol cross-session" in r.stderr


def test_class_map_recovers_a_per_feature_gain_and_shift():
    """The new session's class means are the reference's, each feature stretched and moved:
    class_map finds that map, and the class-aligned model folds it into the ordinary file."""
    rng = np.random.default_rng(3)
    means = rng.normal(0, 2, (4, 6))                              # 4 classes, 6 features
    yref = np.repeat(np.arange(4), 50)
    Zref = means[yref] + rng.normal(0, 0.1, (200, 6))
    gain, shift = np.array([1.0, 2.0, 0.5, 1.5, 3.0, 0.8]), np.array([0.0, 1.0, -2.0, 0.5, 3.0, -1.0])
    y = np.repeat(np.arange(4), 30)
    Z = (means[y] - shift) / gain + rng.normal(0, 0.02, (120, 6))  # a (Z) + b takes it back
    a, b = class_map(Z, y, Zref, yref)
    assert a == pytest.approx(gain, rel=0.05) and b == pytest.approx(shift, abs=0.15)
    a1, b1 = class_map(Z, np.zeros(120, int), Zref, yref)          # one class: nothing to fit
    assert (a1 == 1).all() and (b1 == 0).all()


def graded_session(seed, gain, counts, grades=(1.0, 2.0, 3.5)):
    """rest, a weak and a strong contraction on channels 0-3, every channel scaled by gain."""
    rng = np.random.default_rng(seed)
    return [(rng.normal(0, 1, (n, 8)) * np.r_[[g] * 4, [1.0] * 4] * gain, c)
            for c, (g, n) in enumerate(zip(grades, counts))]


def test_class_aligned_holds_where_the_new_mix_is_mostly_rest():
    """A session's mean and spread are those of its mix: the new session's few repetitions hold
    mostly rest, so `aligned` moves it by the wrong amount; the class means do not care how
    much of each class there is."""
    earlier = [graded_session(1, 1.0, (1500, 1500, 1500)), graded_session(2, 1.0, (1500, 1500, 1500))]
    new = graded_session(3, 2.0, (1400, 150, 150))           # an electrode gain of 2, mostly rest
    test = graded_session(4, 2.0, (1500, 1500, 1500))
    acc = {m: (lambda c, n: c / n)(*score(adapt(earlier, new, 200.0, 8, ("rest", "weak", "strong"),
                                                DEFAULTS, m), test))
           for m in ("class-aligned", "aligned")}
    assert acc["class-aligned"] > 0.98 and acc["aligned"] < 0.8, acc


def test_class_shift_moves_each_class_mean_by_lambda():
    Z = np.array([[0.0, 0.0], [2.0, 2.0], [10.0, 0.0], [12.0, 0.0], [5.0, 5.0]])
    y = np.array([0, 0, 1, 1, 2])
    Zn = np.array([[4.0, 1.0], [4.0, 3.0], [11.0, 8.0]])
    yn = np.array([0, 0, 1])                                   # class 2 not in the new session
    out = class_shift(Z, y, Zn, yn, 0.5)
    # class 0: mean (1, 1) -> halfway to (4, 2) = (2.5, 1.5); class 1: (11, 0) -> (11, 4); class 2 unmoved
    assert out[y == 0].mean(axis=0) == pytest.approx([2.5, 1.5])
    assert out[y == 1].mean(axis=0) == pytest.approx([11.0, 4.0])
    assert (out[y == 2] == Z[y == 2]).all()
    assert out[1] - out[0] == pytest.approx(Z[1] - Z[0])       # the spread is kept
    assert (class_shift(Z, y, Zn, yn, 0.0) == Z).all() and (Z[0] == 0).all()  # lambda 0, and Z untouched


def jittered_session(seed, patterns, reps, n=300, jitter=0.3):
    """Per class, `reps` repetitions of 8-channel noise scaled by the class's channel pattern,
    each repetition's pattern off by its own random gain per channel (a gesture is never held
    the same way twice)."""
    rng = np.random.default_rng(seed)
    return [(rng.normal(0, 1, (n, 8)) * np.asarray(p) * np.exp(rng.normal(0, jitter, 8)), c)
            for c, p in enumerate(patterns) for _ in range(reps)]


def test_class_shifted_follows_a_gesture_performed_differently():
    """One gesture moved to other channels in the new session (an electrode over another muscle
    for it alone), which no per-feature map undoes. Its one new repetition is a tight cluster
    where the held-out repetitions scatter; the earlier repetitions' spread, moved halfway to the
    new mean, covers them better."""
    rest, a, b, c = [1.0] * 8, [3, 3, 3, 3, 1, 1, 1, 1], [1, 1, 1, 1, 3, 3, 3, 3], [1, 1, 3, 3, 3, 3, 1, 1]
    b_new = [3, 3, 1, 1, 2, 2, 1, 1]
    names = ("rest", "a", "b", "c")
    acc = {m: [] for m in ("class-shifted", "class-aligned")}
    for seed in range(3):
        earlier = [jittered_session(10 * seed + i, (rest, a, b, c), 4) for i in (1, 2)]
        new = jittered_session(10 * seed + 3, (rest, a, b_new, c), 1)
        test = jittered_session(10 * seed + 4, (rest, a, b_new, c), 4)
        for m in acc:
            model = adapt(earlier, new, 200.0, 8, names, DEFAULTS, m)
            shift = CLASS_SHIFT if m == "class-shifted" else None
            assert model.report["adaptation"] == m and model.report.get("class_shift") == shift
            acc[m].append((lambda k, n: k / n)(*score(model, test)))
    assert np.mean(acc["class-shifted"]) > np.mean(acc["class-aligned"]) + 0.01, acc
