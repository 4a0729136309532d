"""Forearm pitch discretisation, seed 000 §III: {c^k, theta_1^k in Theta} turns N gestures into N x bins."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from protocol.messages import PITCH


class PitchBins:
    """Bins over the forearm pitch: ``n_bins`` equal-width bins over [-90, 90] degrees, or
    explicit ``edges`` (degrees, increasing). Bin k holds edges[k-1] < pitch <= edges[k], so
    seed 000's c15 split (theta > -60 vs theta <= -60) is edges [-60]: bin 0 at or below, bin 1 above."""

    def __init__(self, n_bins: int = 0, edges: Sequence[float] = ()):
        if edges:
            e = np.asarray(edges, float)
            if not np.all(np.isfinite(e)) or np.any(np.diff(e) <= 0) or e[0] <= PITCH[0] or e[-1] >= PITCH[1]:
                raise ValueError(f"pitch edges {list(edges)}: expected increasing degrees inside ({PITCH[0]}, {PITCH[1]})")
            if len(e) > 63:
                raise ValueError(f"pitch edges: {len(e)}, expected at most 63 (64 bins)")
            self.edges, self.n_bins = e, len(e) + 1
            return
        if n_bins < 0 or n_bins > 64:
            raise ValueError(f"pitch bins: {n_bins}, expected 0 (off) .. 64")
        self.n_bins = n_bins
        self.edges = np.linspace(PITCH[0], PITCH[1], n_bins + 1)[1:-1] if n_bins else np.zeros(0)

    def __call__(self, pitch_deg: float | None) -> int:
        """The bin index 0..n_bins-1, or -1 when binning is off or no pitch is known."""
        if not self.n_bins or pitch_deg is None:
            return -1
        return int(np.searchsorted(self.edges, pitch_deg, side="left"))


def parse_edges(text: str) -> tuple[float, ...]:
    """``--pitch-edges -60`` or ``-60,0,30``: the edges of PitchBins, degrees."""
    try:
        edges = tuple(float(x) for x in text.split(",") if x.strip())
        PitchBins(edges=edges)
    except ValueError as e:
        raise ValueError(f"--pitch-edges {text!r}: {e}") from None
    return edges
