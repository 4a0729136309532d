"""Windows of length and increment in ms, offline (a whole segment) or streaming (blocks)."""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view


def to_samples(ms: float, fs: float) -> int:
    """Milliseconds -> a whole number of samples (at least one)."""
    return max(1, int(round(ms * fs / 1000.0)))


def windows(x: np.ndarray, length: int, step: int) -> np.ndarray:
    """(n_windows, length, n_channels) views of x (n_samples, n_channels); windows wholly inside x."""
    if len(x) < length:
        return np.zeros((0, length, x.shape[1]), dtype=x.dtype)
    v = sliding_window_view(x, length, axis=0)[::step]
    return np.moveaxis(v, -1, -2)


class Windower:
    """Streaming: push blocks, get every window that completes, with its last sample's index."""

    def __init__(self, length: int, step: int, n_channels: int):
        if length < 2 or step < 1:
            raise ValueError(f"window of {length} samples every {step}: need length >= 2 and step >= 1")
        self.length = length
        self.step = step
        self.buf = np.zeros((0, n_channels))
        self.seen = 0          # samples pushed so far
        self.next_end = length  # sample count at which the next window completes

    def push(self, block: np.ndarray) -> list[tuple[int, np.ndarray]]:
        """Windows completed by this block as (index of the window's last sample, window)."""
        self.buf = np.concatenate((self.buf, block)) if len(self.buf) else np.asarray(block, dtype=np.float64)
        self.seen += len(block)
        out = []
        while self.next_end <= self.seen:
            stop = len(self.buf) - (self.seen - self.next_end)
            out.append((self.next_end - 1, self.buf[stop - self.length:stop]))
            self.next_end += self.step
        # keep only what the next window needs: samples from its start on
        keep = min(len(self.buf), max(0, self.seen - (self.next_end - self.length)))
        self.buf = self.buf[len(self.buf) - keep:]
        return out
