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


def featurise(parts: list[Part], fs: float, s: Settings, rest: int = 0) -> tuple[np.ndarray, np.ndarray]:
    threshold = onset_threshold(parts, fs, s, rest) if s.onset_detect else None
    X, y = [], []
    for x, label in parts:
        f = window_features(x, fs, s)
        if len(f) and threshold is not None and label != rest:
            f = f[skip_before_onset(x, fs, s, threshold):]
        if len(f):
            X.append(f)
            y.append(np.full(len(f), label))
    if not X:
        raise ValueError(f"no training window: every part is shorter than {s.window_ms} ms")
    return np.concatenate(X), np.concatenate(y)


def train(parts: list[Part], fs: float, n_channels: int, class_names: tuple[str, ...],
          s: Settings, model_id: str = "") -> EdgeModel:
    X, y = featurise(parts, fs, s)
    if len(np.unique(y)) < 2:
        raise ValueError(f"training data holds one class only ({class_names[int(y[0])]}); need two or more")
    clf = classifiers.make(s.classifier).fit(X, y)
    return EdgeModel(s, fs, n_channels, tuple(class_names), clf, ForceRange.fit(rho(X), y), model_id,
                     report={"n_train_windows": int(len(X))})
