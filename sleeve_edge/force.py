"""Force from the feature norm, seed 000 §IV-B: rho = ||x||, with each class's rho_min / rho_max.

Seed 000 eq. 1 interpolates a speed between v_min and v_max as rho moves from
rho_min to rho_max of the decided class's training windows; the sleeve
publishes rho raw and normalised to 0..1 so the interpreter can apply eq. 1.
"""

from __future__ import annotations

import numpy as np


def rho(x: np.ndarray) -> np.ndarray:
    """2-norm of the feature vector(s) (seed 000 §IV-B)."""
    return np.linalg.norm(np.atleast_2d(x), axis=-1)


class ForceRange:
    """Per-class rho_min and rho_max, from calibration windows."""

    def __init__(self, classes: np.ndarray, rho_min: np.ndarray, rho_max: np.ndarray):
        self.classes, self.rho_min, self.rho_max = np.asarray(classes), np.asarray(rho_min), np.asarray(rho_max)
        self._by_label = {int(c): (float(lo), float(hi)) for c, lo, hi in zip(self.classes, self.rho_min, self.rho_max)}

    @classmethod
    def fit(cls, rhos: np.ndarray, y: np.ndarray) -> "ForceRange":
        classes = np.unique(y)
        lo = np.array([rhos[y == c].min() for c in classes])
        hi = np.array([rhos[y == c].max() for c in classes])
        return cls(classes, lo, hi)

    def normalise(self, value: float, label: int) -> float:
        """(rho - rho_min) / (rho_max - rho_min) clipped to 0..1 (the cases of seed 000 eq. 1)."""
        if label not in self._by_label:
            return 0.0
        lo, hi = self._by_label[label]
        if hi <= lo:
            return 1.0 if value >= hi else 0.0
        return min(max((value - lo) / (hi - lo), 0.0), 1.0)
