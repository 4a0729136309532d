"""Seed 004 §2.4.4 stabilisation of a mimicked end-effector target.

Mean of the last ``average_samples`` targets, a minimum interval between
commands (rate limit), a deadband below which the applied target does not
move, and workspace clamps. Invalid input (lost or NaN arm angles) holds the
last valid target (seed 001 §V).
"""

from __future__ import annotations

from collections import deque

import numpy as np


class Stabiliser:
    def __init__(self, average_samples: int, min_interval_s: float, deadband: float,
                 lo: tuple, hi: tuple):
        self.buf: deque[np.ndarray] = deque(maxlen=average_samples)
        self.min_interval_ns = int(min_interval_s * 1e9)
        self.deadband = deadband
        self.lo = np.asarray(lo, float)
        self.hi = np.asarray(hi, float)
        self.applied: np.ndarray | None = None
        self.last_sent_ns: int | None = None

    def reset(self) -> None:
        self.buf.clear()
        self.applied = None
        self.last_sent_ns = None

    def step(self, target: np.ndarray | None, t_ns: int) -> np.ndarray | None:
        """The target to send now, or None when the rate limit says wait."""
        if target is not None and np.all(np.isfinite(target)):
            self.buf.append(np.asarray(target, float))
        if not self.buf:
            return None
        if self.last_sent_ns is not None and t_ns - self.last_sent_ns < self.min_interval_ns:
            return None
        mean = np.clip(np.mean(self.buf, axis=0), self.lo, self.hi)
        if self.applied is None or np.linalg.norm(mean - self.applied) >= self.deadband:
            self.applied = mean
        self.last_sent_ns = t_ns
        return self.applied.copy()
