"""What the EMG levels in a sleeve's calibration report mean, so sleeve and interpreter agree.

Seed 001's grasp normalises a flexor and an extensor channel by the user's own Ymin and
Ymax (eq. 24), measured in MAV2 (eq. 22) of offset-removed windows of the filtered EMG.
The sleeve measures, for every gesture it was calibrated on, each channel's median MAV2
over 200 ms windows (``levels``) and puts them in its calibration report as
``emg_levels``; the interpreter's grasp picks its channels and ranges from them and windows
the sleeve's filtered stream the same way. One definition, here.
"""

from __future__ import annotations

import numpy as np

WINDOW_MS = 200.0  # seed 001's grasp window


def mav2(x: np.ndarray) -> float:
    """Seed 001 eq. 22: MAV with the continuous trapezoid weight w_i."""
    n = len(x)
    i = np.arange(1, n + 1)
    w = np.where(i < 0.25 * n, 4.0 * i / n, np.where(i <= 0.75 * n, 1.0, 4.0 * (n - i) / n))
    return float(np.mean(w * np.abs(x)))


def window_samples(fs: float, window_ms: float = WINDOW_MS) -> int:
    return max(2, int(round(window_ms * fs / 1000.0)))


def window_mav2(x: np.ndarray, n_window: int) -> np.ndarray:
    """(n_windows, channels) MAV2 of consecutive, offset-removed windows of x (samples, channels)."""
    n = len(x) // n_window
    if n < 1:
        raise ValueError(f"emg levels: {len(x)} samples, fewer than one {n_window}-sample window")
    w = x[: n * n_window].reshape(n, n_window, -1)
    w = w - w.mean(axis=1, keepdims=True)
    return np.array([[mav2(win[:, c]) for c in range(w.shape[2])] for win in w])


def levels(recordings: list[np.ndarray], fs: float, window_ms: float = WINDOW_MS) -> list[float]:
    """Each channel's median MAV2 over the windows of a gesture's filtered recordings
    (each (samples, channels); a recording shorter than a window adds none)."""
    n = window_samples(fs, window_ms)
    rows = [window_mav2(np.asarray(x, float), n) for x in recordings if len(x) >= n]
    if not rows:
        raise ValueError(f"emg levels: no recording of at least one {window_ms:g} ms window")
    return [float(v) for v in np.median(np.concatenate(rows), axis=0)]
