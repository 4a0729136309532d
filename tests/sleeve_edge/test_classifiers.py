import numpy as np
import pytest
from sklearn.svm import SVC

from sleeve_edge.classifiers import L1Template, Lda, RbfSvm, make
from sleeve_edge.postprocess import MajorityVote, reject, vote_sequence


def blobs(n=60, d=5, k=4, sep=3.0, seed=0):
    centers = np.random.default_rng(99).standard_normal((k, d)) * sep
    rng = np.random.default_rng(seed)
    y = np.repeat(np.arange(k), n)
    return centers[y] + rng.standard_normal((len(y), d)), y


def test_svm_decision_matches_libsvm():
    X, y = blobs(sep=1.0)
    m = RbfSvm(C=1.0).fit(X, y)
    ref = SVC(C=1.0, gamma="scale", decision_function_shape="ovo").fit(m.std(X), y)
    Xt, _ = blobs(seed=5, sep=1.0)
    np.testing.assert_allclose(m._decision(m.std(Xt)), ref.decision_function(m.std(Xt)), atol=1e-8)
    np.testing.assert_array_equal(m.predict(Xt)[0], ref.predict(m.std(Xt)))


def test_svm_binary_predicts_like_libsvm():
    X, y = blobs(k=2, sep=1.0)
    m = RbfSvm().fit(X, y)
    ref = SVC(gamma="scale").fit(m.std(X), y)
    Xt, _ = blobs(k=2, seed=7, sep=1.0)
    np.testing.assert_array_equal(m.predict(Xt)[0], ref.predict(m.std(Xt)))


def test_svm_confidence_is_the_winners_closest_call():
    """logistic(2 m), m the winner's smallest one-vs-one decision value, from libsvm's own values."""
    X, y = blobs(sep=1.0)
    m = RbfSvm(C=1.0).fit(X, y)
    ref = SVC(C=1.0, gamma="scale", decision_function_shape="ovo").fit(m.std(X), y)
    Xt, _ = blobs(seed=5, sep=1.0)
    f = ref.decision_function(m.std(Xt))
    pairs = [(i, j) for i in range(4) for j in range(i + 1, 4)]
    pred, conf = m.predict(Xt)
    for row, w, c in zip(f, pred, conf):
        closest = min(v if i == w else -v for v, (i, j) in zip(row, pairs) if w in (i, j))
        assert c == pytest.approx(1 / (1 + np.exp(-2 * closest)), abs=1e-9)
    lost_a_pair = [min(v if i == w else -v for v, (i, j) in zip(row, pairs) if w in (i, j)) < 0
                   for row, w in zip(f, pred)]
    assert any(lost_a_pair) and all((conf < 0.5) == np.array(lost_a_pair))  # a non-unanimous winner is unsure


@pytest.mark.parametrize("name", ["svm", "lda", "l1"])
def test_each_classifier_separates_blobs(name):
    X, y = blobs()
    Xt, yt = blobs(seed=1)
    m = make(name).fit(X, y)
    pred, conf = m.predict(Xt)
    assert (pred == yt).mean() > 0.95
    assert ((conf >= 0) & (conf <= 1)).all()


def test_lda_is_bayes_optimal_on_shared_covariance():
    # two classes at +-1 on the first axis: the boundary is x0 = 0
    X = np.array([[-1.0, 0], [-1, 1], [-1, -1], [1, 0], [1, 1], [1, -1]])
    y = np.array([0, 0, 0, 1, 1, 1])
    m = Lda().fit(X, y)
    pred, conf = m.predict(np.array([[-0.1, 5.0], [0.1, -5.0]]))
    assert list(pred) == [0, 1]


def test_l1_template_is_seed003_eq2():
    # templates (after standardising) are class means; the lowest sum |I - D| wins
    X = np.array([[0.0, 0.0], [0.0, 0.0], [4.0, 4.0], [4.0, 4.0]])
    y = np.array([0, 0, 1, 1])
    m = L1Template().fit(X, y)
    pred, conf = m.predict(np.array([[1.0, 1.0], [3.5, 2.0]]))
    assert list(pred) == [0, 1]
    # scores in standardised units (scale 2): |0.5|+|0.5| = 1 vs 3 -> margin (3 - 1) / 3
    assert conf[0] == pytest.approx(2 / 3)


def test_rejection_and_vote():
    assert reject(3, 0.4, 0.5, rest=0) == (0, True)
    assert reject(3, 0.6, 0.5, rest=0) == (3, False)
    v = MajorityVote(3)
    assert [v(x) for x in [1, 2, 2, 1, 1]] == [1, 2, 2, 2, 1]
    np.testing.assert_array_equal(vote_sequence(np.array([5, 5, 3, 5, 3, 3]), 3), [5, 5, 5, 5, 3, 3])
    with pytest.raises(ValueError):
        MajorityVote(0)
