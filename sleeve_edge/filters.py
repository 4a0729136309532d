"""Streaming band-pass and notch filtering that keeps its state across blocks.

Second-order sections (scipy sosfilt) with the filter state carried from one
block to the next, so filtering a signal block by block gives exactly the
offline result of filtering it in one go.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

# A stream (and every calibration recording) starts from zero filter state; the band-pass
# rings on the first samples' offset for a few of its 20 Hz periods. Windows that start
# inside this time carry that transient rather than muscle activity, so neither training
# nor live decisions use them.
SETTLE_MS = 100.0


def settle_samples(fs: float) -> int:
    return int(round(SETTLE_MS * fs / 1000.0))


@dataclass(frozen=True)
class FilterSettings:
    band_hz: tuple[float, float] | None = (20.0, 450.0)
    notch_hz: float | None = 50.0
    notch_q: float = 30.0
    order: int = 4


def design(fs: float, s: FilterSettings) -> np.ndarray | None:
    """SOS of the band-pass (upper edge clipped below Nyquist) cascaded with the notch; None if neither applies."""
    nyq = fs / 2.0
    sections = []
    if s.band_hz is not None:
        lo, hi = s.band_hz
        hi = min(hi, 0.95 * nyq)
        if lo >= hi:
            raise ValueError(f"band-pass {lo}-{s.band_hz[1]} Hz leaves nothing below Nyquist {nyq} Hz")
        sections.append(signal.butter(s.order, [lo, hi], btype="bandpass", fs=fs, output="sos"))
    if s.notch_hz is not None and s.notch_hz < 0.95 * nyq:
        b, a = signal.iirnotch(s.notch_hz, s.notch_q, fs=fs)
        sections.append(signal.tf2sos(b, a))
    return np.vstack(sections) if sections else None


class StreamingFilter:
    """Filter (n_samples, n_channels) blocks; state persists between calls.

    Short blocks (the usual case: one window step) go through the same linear
    filter written as block matrices, y = H x + O z and z' = P z + G x, where z
    is sosfilt's state: sosfilt's per-call overhead is far larger than the
    arithmetic of a 25-sample block. The matrices are built by running sosfilt
    itself on unit inputs and unit states, so both paths are the same filter.
    """

    MATRIX_MAX = 64  # longer blocks go straight to sosfilt

    def __init__(self, fs: float, n_channels: int, settings: FilterSettings = FilterSettings()):
        self.fs = fs
        self.n_channels = n_channels
        self.sos = design(fs, settings)
        self._blocks: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
        self.reset()

    def reset(self) -> None:
        # zero initial state: a stream starts from silence, as the offline reference does
        self.zi = None if self.sos is None else np.zeros((self.sos.shape[0], 2, self.n_channels))

    def _matrices(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if n not in self._blocks:
            k = self.sos.shape[0] * 2
            H, G = signal.sosfilt(self.sos, np.eye(n), axis=0, zi=np.zeros((self.sos.shape[0], 2, n)))
            O, P = signal.sosfilt(self.sos, np.zeros((n, k)), axis=0, zi=np.eye(k).reshape(-1, 2, k))
            self._blocks[n] = (H, O, G.reshape(k, n), P.reshape(k, k))
        return self._blocks[n]

    def __call__(self, block: np.ndarray) -> np.ndarray:
        x = np.asarray(block, dtype=np.float64)
        if self.sos is None or len(x) == 0:
            return x
        if len(x) > self.MATRIX_MAX:
            y, self.zi = signal.sosfilt(self.sos, x, axis=0, zi=self.zi)
            return y
        H, O, G, P = self._matrices(len(x))
        z = self.zi.reshape(-1, self.n_channels)
        y = H @ x + O @ z
        self.zi = (P @ z + G @ x).reshape(self.zi.shape)
        return y


def filter_offline(x: np.ndarray, fs: float, settings: FilterSettings = FilterSettings()) -> np.ndarray:
    """The whole signal at once, from zero state: the reference the stream must equal."""
    sos = design(fs, settings)
    x = np.asarray(x, dtype=np.float64)
    return x if sos is None else signal.sosfilt(sos, x, axis=0)
