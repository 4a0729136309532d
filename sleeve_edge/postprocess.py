"""After the classifier: rejection of unsure decisions and an optional majority vote."""

from __future__ import annotations

from collections import deque

import numpy as np


def reject(label: int, confidence: float, threshold: float, rest: int) -> tuple[int, bool]:
    """Below the confidence threshold a decision becomes rest (no command); returns (label, rejected)."""
    if confidence < threshold:
        return rest, True
    return label, False


class MajorityVote:
    """The most frequent of the last k labels (ties go to the most recent of the tied labels)."""

    def __init__(self, k: int = 1):
        if k < 1:
            raise ValueError(f"vote: k = {k}, must be at least 1")
        self.k = k
        self.recent: deque[int] = deque(maxlen=k)

    def __call__(self, label: int) -> int:
        self.recent.append(label)
        if self.k == 1:
            return label
        counts: dict[int, int] = {}
        for x in self.recent:
            counts[x] = counts.get(x, 0) + 1
        best = max(counts.values())
        return next(x for x in reversed(self.recent) if counts[x] == best)


def vote_sequence(labels: np.ndarray, k: int) -> np.ndarray:
    """MajorityVote applied along a sequence of decisions (offline evaluation)."""
    v = MajorityVote(k)
    return np.array([v(int(x)) for x in labels], dtype=np.int64)
