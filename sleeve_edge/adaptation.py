"""A returning user: earlier sessions plus K new repetitions of each gesture -> a model for the new session.

The sleeve comes off and goes back on; the electrodes shift, so the feature
distribution of the new session is the old one moved and stretched. The
field's answers, each measured on myo-readings (docs/sleeve_edge.md):

- ``pooled``: retrain on the earlier sessions' data and the new repetitions
  together (the new ones as one more session);
- ``aligned``: feature-space alignment before pooling. Every session's feature
  rows are standardised by that session's own mean and spread (the earlier
  sessions by their calibration data, the new one by its K repetitions), so a
  shift or gain per channel, which the log features turn into a shift, is taken
  out; the classifier is trained on the aligned rows of all sessions. A
  session's mean and spread are those of its mix of gestures and rest, and K
  repetitions with a share of the rest file are not the earlier sessions' mix.
- ``class-aligned``: ``aligned``, then the new session's rows are
  mapped, feature by feature, by the affine map that takes its class means
  closest (least squares over the classes) to the earlier sessions' pooled
  class means. The K repetitions are labelled, so the map can use what each
  gesture looks like rather than the mix alone: a gesture performed harder or
  an electrode that moved changes the spread between classes, which a session's
  overall mean and spread do not see.
- ``class-shifted`` (the default): ``class-aligned``, then the earlier
  sessions' rows of each class are moved a share ``CLASS_SHIFT`` of the way
  from their pooled class mean to the new session's mean of that class, every
  row alike, so the class's spread is kept. This is adaptive LDA's mean update
  (Vidovic et al. 2016, IEEE TNSRE 24(9), "covariate shift adaptation": each
  class mean a convex combination (1 - lambda) mu_old + lambda mu_new) applied
  to the training rows, so any classifier gets it. What is left after the
  per-feature map (one gesture performed differently, an electrode that moved
  over another muscle for that gesture alone) is class-specific, and K
  repetitions are too few to learn a class's spread from but enough for its
  mean.

``class-shifted`` and its lambda of 0.5 were chosen by validation on training
parts only (``sleevelink dataset cv PATH --adapt-reps K``, docs/sleeve_edge.md).

The new session's transform is folded into the classifier's own standardiser
(or LDA's weights), so the model file is the ordinary one and the live core
needs nothing new.
"""

from __future__ import annotations

import numpy as np

from . import classifiers
from .force import ForceRange
from .model_store import EdgeModel
from .settings import Settings
from .training import Part, featurise

# each method's steps, in order: "session" standardises every session by its own mean and spread,
# "class_map" maps the new one by its class means, "class_shift" moves the earlier classes
STEPS = {"class-shifted": ("session", "class_map", "class_shift"), "class-aligned": ("session", "class_map"),
         "aligned": ("session",), "pooled": ()}
METHODS = tuple(STEPS)  # the first is the default
CLASS_SHIFT = 0.5  # lambda: the share of the way each earlier class mean moves to the new session's
SLOPE_RANGE = (0.1, 10.0)  # a class-aligned slope outside it says the classes do not line up: clipped


def session_stats(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    sd = X.std(axis=0)
    return X.mean(axis=0), np.where(sd > 1e-12, sd, 1.0)


def class_map(Z: np.ndarray, y: np.ndarray, Zref: np.ndarray, yref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per feature, slope a and offset b with a·(class means of Z) + b closest, in least squares
    over the classes both have, to the class means of Zref. Fewer than two shared classes: the
    identity."""
    shared = np.intersect1d(np.unique(y), np.unique(yref))
    if len(shared) < 2:
        return np.ones(Z.shape[1]), np.zeros(Z.shape[1])
    A = np.array([Z[y == c].mean(axis=0) for c in shared])
    B = np.array([Zref[yref == c].mean(axis=0) for c in shared])
    dA, dB = A - A.mean(axis=0), B - B.mean(axis=0)
    var = (dA**2).sum(axis=0)
    a = np.clip(np.where(var > 1e-12, (dA * dB).sum(axis=0) / np.where(var > 1e-12, var, 1.0), 1.0), *SLOPE_RANGE)
    return a, B.mean(axis=0) - a * A.mean(axis=0)


def class_shift(Z: np.ndarray, y: np.ndarray, Zn: np.ndarray, yn: np.ndarray,
                lam: float = CLASS_SHIFT) -> np.ndarray:
    """Z with each class's rows moved by lam · (Zn's mean of that class - Z's): its mean becomes
    (1 - lam) mu_old + lam mu_new, its spread stays. Classes Zn lacks are not moved."""
    out = Z.copy()
    for c in np.intersect1d(np.unique(y), np.unique(yn)):
        out[y == c] += lam * (Zn[yn == c].mean(axis=0) - Z[y == c].mean(axis=0))
    return out


def fold_alignment(clf: classifiers.Classifier, mean: np.ndarray, scale: np.ndarray) -> None:
    """Make clf, trained on z = (x - mean) / scale, take x itself."""
    if isinstance(clf, classifiers.Lda):
        clf.intercept = clf.intercept - clf.coef @ (mean / scale)
        clf.coef = clf.coef / scale
    else:  # (x - mean) / scale standardised again by (M, S) is x standardised by (mean + M scale, scale S)
        clf.std = classifiers.Standardiser(mean + clf.std.mean * scale, scale * clf.std.scale)


def adapt(earlier: list[list[Part]], new: list[Part], fs: float, n_channels: int, class_names: tuple[str, ...],
          s: Settings, method: str = METHODS[0], model_id: str = "", lam: float = CLASS_SHIFT) -> EdgeModel:
    """A model for the new session from the earlier sessions' parts and the new session's few parts
    (``lam``: class-shifted's share of the way)."""
    if method not in STEPS:
        raise ValueError(f"adaptation {method!r}: choose from {', '.join(METHODS)}")
    steps = STEPS[method]
    Xn, yn, rn = featurise(new, fs, s, with_rho=True)
    Xs, ys = [], []
    for parts in earlier:
        X, y = featurise(parts, fs, s)
        if "session" in steps:
            m, sd = session_stats(X)
            X = (X - m) / sd
        Xs.append(X)
        ys.append(y)
    X, y = np.concatenate(Xs), np.concatenate(ys)
    mn, sdn = session_stats(Xn) if "session" in steps else (np.zeros(Xn.shape[1]), np.ones(Xn.shape[1]))
    if "class_map" in steps:
        # z' = a (x - mn) / sdn + b  is  (x - (mn - b sdn / a)) / (sdn / a)
        a, b = class_map((Xn - mn) / sdn, yn, X, y)
        mn, sdn = mn - b * sdn / a, sdn / a
    Zn = (Xn - mn) / sdn
    if "class_shift" in steps:
        X = class_shift(X, y, Zn, yn, lam)
    X, y = np.concatenate([X, Zn]), np.concatenate([y, yn])
    clf = classifiers.make(s.classifier).fit(X, y)
    if "session" in steps:
        fold_alignment(clf, mn, sdn)
    # force is the new session's own: its electrodes' gain is what rho is measured with
    return EdgeModel(s, fs, n_channels, tuple(class_names), clf, ForceRange.fit(rn, yn), model_id,
                     report={"n_train_windows": int(len(X)), "n_new_windows": int(len(Xn)), "adaptation": method}
                     | ({"class_shift": lam} if "class_shift" in steps else {}))
