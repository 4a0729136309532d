"""From labelled signal parts to a trained EdgeModel: windows, features, classifier, force range."""

from __future__ import annotations

import numpy as np

from . import classifiers
from .features import extract
from .force import ForceRange, rho
from .model_store import EdgeModel
from .settings import Settings
from .windows import to_samples, windows

Part = tuple[np.ndarray, int]  # (filtered samples, label)


def window_features(x: np.ndarray, fs: float, s: Settings) -> np.ndarray:
    """Feature rows of every window wholly inside x."""
    w = windows(x, to_samples(s.window_ms, fs), to_samples(s.step_ms, fs))
    if len(w) == 0:
        return np.zeros((0, 0))
    return extract(w.astype(np.float64, copy=False), s.features)


def _log_power(x: np.ndarray, fs: float, s: Settings) -> np.ndarray:
    w = windows(x, to_samples(s.window_ms, fs), to_samples(s.step_ms, fs))
    return np.log((w.astype(np.float64) ** 2).mean(axis=(1, 2)) + 1e-12)


def onset_threshold(parts: list[Part], fs: float, s: Settings, rest: int) -> float | None:
    """The rest class's 95th percentile of window log-power, or None without rest data."""
    p = [_log_power(x, fs, s) for x, label in parts if label == rest]
    p = [v for v in p if len(v)]
    return float(np.percentile(np.concatenate(p), 95)) if p else None


def skip_before_onset(x: np.ndarray, fs: float, s: Settings, threshold: float) -> int:
    """Windows of a gesture example before its activity first rises above rest (seed 001 uses MAV
    as its onset detector): the operator has not moved yet, so they are not the gesture."""
    above = np.flatnonzero(_log_power(x, fs, s) > threshold)
    return int(above[0]) if len(above) else 0


def training_windows(parts: list[Part], fs: float, s: Settings, rest: int = 0):
    """(windows, label) of each part, without a gesture's windows before its onset when asked."""
    threshold = onset_threshold(parts, fs, s, rest) if s.onset_detect else None
    for x, label in parts:
        w = windows(x, to_samples(s.window_ms, fs), to_samples(s.step_ms, fs)).astype(np.float64, copy=False)
        if len(w) and threshold is not None and label != rest:
            w = w[skip_before_onset(x, fs, s, threshold):]
        if len(w):
            yield w, label


def featurise(parts: list[Part], fs: float, s: Settings, rest: int = 0,
              with_rho: bool = False) -> tuple[np.ndarray, ...]:
    """Feature rows and labels of the training windows (and each window's force rho)."""
    X, y, r = [], [], []
    for w, label in training_windows(parts, fs, s, rest):
        X.append(extract(w, s.features))
        y.append(np.full(len(w), label))
        if with_rho:
            r.append(rho(w))
    if not X:
        raise ValueError(f"no training window: every part is shorter than {s.window_ms} ms")
    out = (np.concatenate(X), np.concatenate(y))
    return (*out, np.concatenate(r)) if with_rho else out


def train(parts: list[Part], fs: float, n_channels: int, class_names: tuple[str, ...],
          s: Settings, model_id: str = "") -> EdgeModel:
    X, y, rhos = featurise(parts, fs, s, with_rho=True)
    if len(np.unique(y)) < 2:
        raise ValueError(f"training data holds one class only ({class_names[int(y[0])]}); need two or more")
    clf = classifiers.make(s.classifier).fit(X, y)
    return EdgeModel(s, fs, n_channels, tuple(class_names), clf, ForceRange.fit(rhos, y), model_id,
                     report={"n_train_windows": int(len(X))})
