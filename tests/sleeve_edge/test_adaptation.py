"""A returning user: alignment folded into the classifier, and the CLI's checks."""

import subprocess
import sys

import numpy as np
import pytest

from sleeve_edge import classifiers
from sleeve_edge.adaptation import adapt, fold_alignment, session_stats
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
        from sleeve_edge.evaluation import score
        c, t = score(model, test)
        acc[method] = c / t
    assert acc["aligned"] > 0.95 and acc["aligned"] >= acc["pooled"]


def test_adapt_reps_needs_cross_session():
    r = subprocess.run([sys.executable, "-m", "sleevelink.cli", "dataset", "eval", str(ROOT / "tests" / "data" /
                        "myo-sample"), "--adapt-reps", "1"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "--adapt-reps: only with --protocol cross-session" in r.stderr
