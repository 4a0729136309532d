"""Forearm pitch discretisation, seed 000 §III: {c^k, theta_1^k in Theta} turns N gestures into N x bins."""

from __future__ import annotations

import numpy as np

from protocol.messages import PITCH


class PitchBins:
    """Equal-width bins over the pitch range [-90, 90] degrees."""

    def __init__(self, n_bins: int = 0):
        if n_bins < 0 or n_bins > 64:
            raise ValueError(f"pitch bins: {n_bins}, expected 0 (off) .. 64")
        self.n_bins = n_bins
        self.edges = np.linspace(PITCH[0], PITCH[1], n_bins + 1)[1:-1] if n_bins else np.zeros(0)

    def __call__(self, pitch_deg: float | None) -> int:
        """The bin index 0..n_bins-1, or -1 when binning is off or no pitch is known."""
        if not self.n_bins or pitch_deg is None:
            return -1
        return int(np.searchsorted(self.edges, pitch_deg, side="right"))
