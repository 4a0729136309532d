"""A returning user: earlier sessions plus K new repetitions of each gesture -> a model for the new session.

The sleeve comes off and goes back on; the electrodes shift, so the feature
distribution of the new session is the old one moved and stretched. Two of
the field's answers, both measured on myo-readings (docs/sleeve_edge.md):

- ``pooled``: retrain on the earlier sessions' data and the new repetitions
  together (the new ones as one more session);
- ``aligned`` (the default): feature-space alignment before pooling. Every
  session's feature rows are standardised by that session's own mean and
  spread (the earlier sessions by their calibration data, the new one by its
  K repetitions, which hold the same mix of gestures and rest), so a shift or
  gain per channel, which the log features turn into a shift, is taken out;
  the classifier is trained on the aligned rows of all sessions. The new
  session's transform is folded into the classifier's own standardiser (or
  LDA's weights), so the model file is the ordinary one and the live core
  needs nothing new.
"""

from __future__ import annotations

import numpy as np

from . import classifiers
from .force import ForceRange
from .model_store import EdgeModel
from .settings import Settings
from .training import Part, featurise

METHODS = ("aligned", "pooled")


def session_stats(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    sd = X.std(axis=0)
    return X.mean(axis=0), np.where(sd > 1e-12, sd, 1.0)


def fold_alignment(clf: classifiers.Classifier, mean: np.ndarray, scale: np.ndarray) -> None:
    """Make clf, trained on z = (x - mean) / scale, take x itself."""
    if isinstance(clf, classifiers.Lda):
        clf.intercept = clf.intercept - clf.coef @ (mean / scale)
        clf.coef = clf.coef / scale
    else:  # (x - mean) / scale standardised again by (M, S) is x standardised by (mean + M scale, scale S)
        clf.std = classifiers.Standardiser(mean + clf.std.mean * scale, scale * clf.std.scale)


def adapt(earlier: list[list[Part]], new: list[Part], fs: float, n_channels: int, class_names: tuple[str, ...],
          s: Settings, method: str = "aligned", model_id: str = "") -> EdgeModel:
    """A model for the new session from the earlier sessions' parts and the new session's few parts."""
    if method not in METHODS:
        raise ValueError(f"adaptation {method!r}: choose from {', '.join(METHODS)}")
    Xn, yn, rn = featurise(new, fs, s, with_rho=True)
    Xs, ys = [], []
    for parts in earlier:
        X, y = featurise(parts, fs, s)
        if method == "aligned":
            m, sd = session_stats(X)
            X = (X - m) / sd
        Xs.append(X)
        ys.append(y)
    mn, sdn = session_stats(Xn)
    Xs.append((Xn - mn) / sdn if method == "aligned" else Xn)
    ys.append(yn)
    X, y = np.concatenate(Xs), np.concatenate(ys)
    clf = classifiers.make(s.classifier).fit(X, y)
    if method == "aligned":
        fold_alignment(clf, mn, sdn)
    # force is the new session's own: its electrodes' gain is what rho is measured with
    return EdgeModel(s, fs, n_channels, tuple(class_names), clf, ForceRange.fit(rn, yn), model_id,
                     report={"n_train_windows": int(len(X)), "n_new_windows": int(len(Xn)), "adaptation": method})
