"""Classifiers behind one interface: fit on feature rows, score new rows, export as arrays.

Every classifier exports its parameters as plain numpy arrays plus a JSON-able
dict (``to_arrays`` / ``from_arrays``) so a model file never holds code
(see model_store.py); prediction is evaluated here from those arrays.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.special import expit


class Classifier:
    name = ""

    def fit(self, X: np.ndarray, y: np.ndarray) -> Classifier:
        raise NotImplementedError

    def predict(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(labels, confidence in 0..1) for rows of X."""
        s, conf = self._scores_conf(np.atleast_2d(X))
        return self.classes[s.argmax(axis=1)], conf

    def _scores_conf(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n, n_classes) scores, higher is better, and the winner's confidence in 0..1."""
        raise NotImplementedError

    def to_arrays(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        raise NotImplementedError


class Standardiser:
    """z = (x - mean) / scale, fitted on training rows (seed 000 trains its SVM on standardised features)."""

    def __init__(self, mean: np.ndarray | None = None, scale: np.ndarray | None = None):
        self.mean, self.scale = mean, scale

    def fit(self, X: np.ndarray) -> Standardiser:
        self.mean = X.mean(axis=0)
        sd = X.std(axis=0)
        self.scale = np.where(sd > 1e-12, sd, 1.0)
        return self

    def __call__(self, X: np.ndarray) -> np.ndarray:
        return (X - self.mean) / self.scale


class RbfSvm(Classifier):
    """RBF-kernel SVM, one-vs-one, on standardised features (seed 000 §III).

    Trained with scikit-learn's libsvm, then kept as support vectors, dual
    coefficients and intercepts; the decision function is evaluated here:
    f_ij(x) = sum_s alpha_s exp(-gamma ||x - sv_s||^2) + b_ij over the
    support vectors of classes i and j, and each f_ij > 0 is a vote for i.

    Confidence is the winner's closest call: its smallest one-vs-one decision
    value m = min_j f_wj (signed for the winner), through the logistic
    1 / (1 + exp(-2 m)), Platt's sigmoid (Platt 1999) with the slope of margins
    scaled to +-1 at the support vectors. It is 0.5 where the winner only just
    beats its nearest rival and below it when the winner lost a pair. The share
    of pairs won says far less: it is 1.0 on most misread windows of a held-out
    stream (docs/interpreter.md, "Intent safety").
    """

    name = "svm"

    def __init__(self, C: float = 1.0, gamma: float | str = "scale"):
        self.C, self.gamma = C, gamma

    def fit(self, X: np.ndarray, y: np.ndarray) -> RbfSvm:
        from sklearn.svm import SVC

        self.std = Standardiser().fit(X)
        Z = self.std(X)
        svc = SVC(C=self.C, kernel="rbf", gamma=self.gamma, decision_function_shape="ovo").fit(Z, y)
        self.classes = svc.classes_
        self.gamma_ = float(svc._gamma)
        self.sv = svc.support_vectors_
        self.n_sv = svc.n_support_
        self.dual = svc.dual_coef_
        self.intercept = svc.intercept_
        self._W = None
        if len(self.classes) == 2:
            # scikit-learn flips the binary sign so that f > 0 means classes_[1]; keep libsvm's
            # one-vs-one convention (f_01 > 0 is a vote for class 0) for every class count
            self.dual, self.intercept = -self.dual, -self.intercept
        return self

    def _pairs(self) -> None:
        """One matrix for all one-vs-one decisions: f = K @ W + b, and one-hot vote matrices."""
        n = len(self.classes)
        starts = np.concatenate(([0], np.cumsum(self.n_sv)))
        pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
        W = np.zeros((len(self.sv), len(pairs)))
        for p, (i, j) in enumerate(pairs):
            si, sj = slice(starts[i], starts[i + 1]), slice(starts[j], starts[j + 1])
            W[si, p] = self.dual[j - 1, si]
            W[sj, p] = self.dual[i, sj]
        self._W = W
        self._win_i = np.eye(n)[[i for i, _ in pairs]]
        self._win_j = np.eye(n)[[j for _, j in pairs]]
        self._sv_sq = (self.sv * self.sv).sum(axis=1)

    def _decision(self, Z: np.ndarray) -> np.ndarray:
        """(n, n_pairs) one-vs-one decision values in libsvm's pair order."""
        if getattr(self, "_W", None) is None:
            self._pairs()
        d2 = (Z * Z).sum(1)[:, None] + self._sv_sq[None, :] - 2.0 * Z @ self.sv.T
        K = np.exp(-self.gamma_ * np.maximum(d2, 0.0))
        return K @ self._W + self.intercept

    def _scores_conf(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f = self._decision(self.std(X))
        won = f > 0  # f_ij > 0 is a vote for i, else for j
        votes = won @ self._win_i + (~won) @ self._win_j
        # as libsvm: most votes wins, a tie goes to the lower class index (argmax takes the first)
        winner = votes.argmax(axis=1)
        side = (self._win_i - self._win_j)[:, winner].T  # per row and pair: +1 winner is i, -1 is j, 0 not in it
        margin = np.where(side != 0, f * side, np.inf).min(axis=1)
        return votes, expit(2.0 * margin)  # 1 / (1 + e^-2m), without overflow far from the boundary

    def to_arrays(self):
        arrays = {"mean": self.std.mean, "scale": self.std.scale, "classes": self.classes,
                  "sv": self.sv, "n_sv": self.n_sv, "dual": self.dual, "intercept": self.intercept}
        return arrays, {"C": self.C, "gamma": self.gamma_}

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray], meta: dict[str, Any]) -> RbfSvm:
        m = cls(C=meta["C"], gamma=meta["gamma"])
        m.std = Standardiser(a["mean"], a["scale"])
        m.classes, m.gamma_ = a["classes"], float(meta["gamma"])
        m.sv, m.n_sv, m.dual, m.intercept = a["sv"], a["n_sv"], a["dual"], a["intercept"]
        m._W = None
        return m


class Lda(Classifier):
    """Linear discriminant analysis with a pooled, slightly shrunk covariance.

    g_k(x) = x' S^-1 mu_k - mu_k' S^-1 mu_k / 2 + log pi_k; softmax of g gives the confidence.
    """

    name = "lda"

    def __init__(self, shrinkage: float = 1e-3):
        self.shrinkage = shrinkage

    def fit(self, X: np.ndarray, y: np.ndarray) -> Lda:
        self.classes = np.unique(y)
        means = np.stack([X[y == c].mean(axis=0) for c in self.classes])
        resid = X - means[np.searchsorted(self.classes, y)]
        cov = resid.T @ resid / max(len(X) - len(self.classes), 1)
        cov += self.shrinkage * np.trace(cov) / len(cov) * np.eye(len(cov))
        inv_means = np.linalg.solve(cov, means.T)  # (d, k)
        prior = np.array([(y == c).mean() for c in self.classes])
        self.coef = inv_means.T
        self.intercept = -0.5 * (means * self.coef).sum(axis=1) + np.log(prior)
        return self

    def _scores_conf(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g = X @ self.coef.T + self.intercept
        e = np.exp(g - g.max(axis=1, keepdims=True))
        return g, (e / e.sum(axis=1, keepdims=True)).max(axis=1)

    def to_arrays(self):
        return {"classes": self.classes, "coef": self.coef, "intercept": self.intercept}, \
            {"shrinkage": self.shrinkage}

    @classmethod
    def from_arrays(cls, a, meta) -> Lda:
        m = cls(meta["shrinkage"])
        m.classes, m.coef, m.intercept = a["classes"], a["coef"], a["intercept"]
        return m


class L1Template(Classifier):
    """One-shot template matching, seed 003 eq. 2: M_score = sum_n |I_n - D_n|, lowest wins.

    Each class's template D is the mean feature row of its one example (seed 003
    eq. 1 averages each channel over a 2 s example). Features are standardised
    by the spread of all training rows so that no one feature dominates the L1
    sum. Confidence is the relative margin (M_2nd - M_best) / M_2nd.
    """

    name = "l1"

    def fit(self, X: np.ndarray, y: np.ndarray) -> L1Template:
        self.classes = np.unique(y)
        self.std = Standardiser().fit(X)
        Z = self.std(X)
        self.templates = np.stack([Z[y == c].mean(axis=0) for c in self.classes])
        return self

    def _scores_conf(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = np.abs(self.std(X)[:, None, :] - self.templates[None]).sum(axis=2)
        if m.shape[1] < 2:
            return -m, np.ones(len(m))
        two = np.sort(m, axis=1)[:, :2]
        return -m, (two[:, 1] - two[:, 0]) / np.maximum(two[:, 1], 1e-12)

    def to_arrays(self):
        return {"classes": self.classes, "mean": self.std.mean, "scale": self.std.scale,
                "templates": self.templates}, {}

    @classmethod
    def from_arrays(cls, a, meta) -> L1Template:
        m = cls()
        m.classes, m.templates = a["classes"], a["templates"]
        m.std = Standardiser(a["mean"], a["scale"])
        return m


CLASSIFIERS: dict[str, type[Classifier]] = {c.name: c for c in (RbfSvm, Lda, L1Template)}


def make(name: str, **kw: Any) -> Classifier:
    if name not in CLASSIFIERS:
        raise ValueError(f"classifier {name!r}: choose from {', '.join(CLASSIFIERS)}")
    return CLASSIFIERS[name](**kw)


def load(name: str, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> Classifier:
    if name not in CLASSIFIERS:
        raise ValueError(f"classifier {name!r} in model file is not one of {', '.join(CLASSIFIERS)}")
    return CLASSIFIERS[name].from_arrays(arrays, meta)
