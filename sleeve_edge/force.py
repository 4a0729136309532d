"""Force from the feature norm, seed 000 §IV-B: rho = ||x||, with each class's rho_min / rho_max.

Seed 000 eq. 1 interpolates a speed between v_min and v_max as rho moves from
rho_min to rho_max of the decided class's training windows; the sleeve
publishes rho raw and normalised to 0..1 so the interpreter can apply eq. 1.

x here is always seed 000's own feature vector, the per-channel standard
deviation of the filtered window, whatever features the classifier uses: its
norm grows with muscle force, which the classifier's log and correlation
features (chosen for accuracy) do not.
"""

from __future__ import annotations

import numpy as np


def rho(window: np.ndarray) -> np.ndarray:
    """||x|| with x the per-channel std of each window (seed 000 §III, §IV-B); window(s): (..., n, ch)."""
    w = np.asarray(window, dtype=np.float64)
    w = w[None] if w.ndim == 2 else w
    # ||std||^2 = sum over channels of the variance = mean of ||x_t||^2 - ||mean||^2: two
    # contractions, no centred copy of the window (this runs once per decision)
    n = w.shape[-2]
    mean = w.sum(axis=-2) / n
    power = np.einsum("...ij,...ij->...", w, w) / n - np.einsum("...j,...j->...", mean, mean)
    return np.sqrt(np.maximum(power, 0.0))


class ForceRange:
    """Per-class rho_min and rho_max, from calibration windows."""

    def __init__(self, classes: np.ndarray, rho_min: np.ndarray, rho_max: np.ndarray):
        self.classes, self.rho_min, self.rho_max = np.asarray(classes), np.asarray(rho_min), np.asarray(rho_max)
        self._by_label = {int(c): (float(lo), float(hi)) for c, lo, hi in zip(self.classes, self.rho_min, self.rho_max)}

    @classmethod
    def fit(cls, rhos: np.ndarray, y: np.ndarray) -> ForceRange:
        classes = np.unique(y)
        lo = np.array([rhos[y == c].min() for c in classes])
        hi = np.array([rhos[y == c].max() for c in classes])
        return cls(classes, lo, hi)

    def range_of(self, label: int) -> tuple[float, float]:
        """(rho_min, rho_max) of a class; (0, 0) for a class without calibration windows."""
        return self._by_label.get(label, (0.0, 0.0))

    def normalise(self, value: float, label: int) -> float:
        """(rho - rho_min) / (rho_max - rho_min) clipped to 0..1 (the cases of seed 000 eq. 1)."""
        if label not in self._by_label:
            return 0.0
        lo, hi = self._by_label[label]
        if hi <= lo:
            return 1.0 if value >= hi else 0.0
        return min(max((value - lo) / (hi - lo), 0.0), 1.0)
