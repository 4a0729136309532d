"""Window features as small named functions.

Each function takes a window array ``x`` of shape (..., n_samples, n_channels)
(one window, or a batch of windows) and returns (..., n_channels) or
(..., k * n_channels): one value (or k values) per channel. Sets of features
are chosen by name (FEATURE_SETS or a comma-separated list).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np

Feature = Callable[[np.ndarray], np.ndarray]
_EPS = 1e-6


def std(x: np.ndarray) -> np.ndarray:
    """Per-channel standard deviation (seed 000 §III): amplitude, invariant to offsets."""
    return x.std(axis=-2)


def mav(x: np.ndarray) -> np.ndarray:
    """Mean absolute value, seed 001 eq. 20."""
    return np.abs(x).mean(axis=-2)


def _weights_mav1(n: int) -> np.ndarray:
    i = np.arange(1, n + 1)
    return np.where((i >= 0.25 * n) & (i <= 0.75 * n), 1.0, 0.5)


def _weights_mav2(n: int) -> np.ndarray:
    # seed 001 eq. 22 prints 4(i - N)/N for the last quarter, which is negative; the
    # continuous trapezoid it describes (Phinyomark et al. 2009) is 4(N - i)/N.
    i = np.arange(1, n + 1)
    mid = (i >= 0.25 * n) & (i <= 0.75 * n)
    return np.where(mid, 1.0, np.where(i < 0.25 * n, 4.0 * i / n, 4.0 * (n - i) / n))


def mav1(x: np.ndarray) -> np.ndarray:
    """Modified MAV with a 1 / 0.5 step window, seed 001 eq. 21."""
    w = _weights_mav1(x.shape[-2])
    return np.einsum("...nc,n->...c", np.abs(x), w) / x.shape[-2]


def mav2(x: np.ndarray) -> np.ndarray:
    """Modified MAV with a trapezoid window, seed 001 eq. 22."""
    w = _weights_mav2(x.shape[-2])
    return np.einsum("...nc,n->...c", np.abs(x), w) / x.shape[-2]


def rms(x: np.ndarray) -> np.ndarray:
    """Root mean square, seed 001 eq. 23."""
    return np.sqrt((x * x).mean(axis=-2))


def wl(x: np.ndarray) -> np.ndarray:
    """Waveform length: sum of absolute sample-to-sample changes (Hudgins et al. 1993)."""
    return np.abs(np.diff(x, axis=-2)).sum(axis=-2)


def zc(x: np.ndarray) -> np.ndarray:
    """Zero crossings: sign changes between consecutive samples of the mean-removed window."""
    c = x - x.mean(axis=-2, keepdims=True)
    return (c[..., 1:, :] * c[..., :-1, :] < 0).sum(axis=-2).astype(np.float64)


def ssc(x: np.ndarray) -> np.ndarray:
    """Slope sign changes: samples that are a strict local maximum or minimum."""
    d1 = x[..., 1:-1, :] - x[..., :-2, :]
    d2 = x[..., 1:-1, :] - x[..., 2:, :]
    return (d1 * d2 > 0).sum(axis=-2).astype(np.float64)


def log_rms(x: np.ndarray) -> np.ndarray:
    """log(RMS): amplitude on a log scale, so a change of force is a shift, not a stretch."""
    return np.log(rms(x) + _EPS)


def log_std(x: np.ndarray) -> np.ndarray:
    """log(std), the log-variance feature up to a factor of 2."""
    return np.log(std(x) + _EPS)


def log_wl(x: np.ndarray) -> np.ndarray:
    """log of the mean absolute change: a frequency-weighted amplitude on a log scale."""
    change = np.abs(x[..., 1:, :] - x[..., :-1, :]).sum(axis=-2)
    return np.log(change / max(x.shape[-2] - 1, 1) + _EPS)


def ar4(x: np.ndarray) -> np.ndarray:
    """Autoregressive coefficients a1..a4 per channel (Yule-Walker on the window).

    Returned channel-major: (..., 4 * n_channels) as [a1(ch0..), a2(ch0..), ...].
    """
    order = 4
    c = x - x.mean(axis=-2, keepdims=True)
    n = c.shape[-2]
    r = np.stack([(c[..., k:, :] * c[..., : n - k, :]).sum(axis=-2) for k in range(order + 1)], axis=-1)
    r = r / (r[..., :1] + _EPS)  # (..., ch, order + 1), normalised autocorrelation
    idx = np.abs(np.arange(order)[:, None] - np.arange(order)[None, :])
    toeplitz = r[..., idx] + 1e-3 * np.eye(order)  # small ridge keeps flat channels solvable
    a = np.linalg.solve(toeplitz, r[..., 1:, None])[..., 0]  # (..., ch, order)
    return np.moveaxis(a, -1, -2).reshape(*a.shape[:-2], -1)


@lru_cache(maxsize=16)
def _triu(n_ch: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    iu = np.triu_indices(n_ch)
    return iu[0], iu[1], np.where(iu[0] == iu[1], 1.0, np.sqrt(2.0))


def logcov(x: np.ndarray) -> np.ndarray:
    """Upper triangle of the matrix logarithm of the channel covariance (log-Euclidean map).

    Carries each channel's log-power (diagonal) and how channels co-vary (off
    diagonal, weighted sqrt(2) so the Euclidean norm matches the matrix one).
    Returns (..., n_channels * (n_channels + 1) / 2).
    """
    n_ch = x.shape[-1]
    c = x - x.mean(axis=-2, keepdims=True)
    cov = np.swapaxes(c, -1, -2) @ c / max(c.shape[-2] - 1, 1)
    ridge = 1e-3 * np.trace(cov, axis1=-2, axis2=-1) / n_ch + _EPS  # keeps a silent channel finite
    cov = cov + ridge[..., None, None] * np.eye(n_ch)
    w, v = np.linalg.eigh(cov)
    logm = (v * np.log(w)[..., None, :]) @ np.swapaxes(v, -1, -2)
    i, j, weight = _triu(n_ch)
    return logm[..., i, j] * weight


@lru_cache(maxsize=16)
def _offdiag(n_ch: int) -> tuple[np.ndarray, np.ndarray]:
    return np.triu_indices(n_ch, k=1)


def logcorr(x: np.ndarray) -> np.ndarray:
    """Each channel's log-variance and the Fisher z of every channel pair's correlation.

    The same information as the covariance (how strongly each channel is active and
    how channels co-vary) without an eigen-decomposition, so it is cheap per window.
    Returns (..., n_channels * (n_channels + 1) / 2).
    """
    c = x - x.mean(axis=-2, keepdims=True)
    cov = np.swapaxes(c, -1, -2) @ c / max(c.shape[-2] - 1, 1)
    var = np.diagonal(cov, axis1=-2, axis2=-1) + _EPS
    inv_sd = 1.0 / np.sqrt(var)
    corr = cov * inv_sd[..., :, None] * inv_sd[..., None, :]
    i, j = _offdiag(x.shape[-1])
    return np.concatenate((np.log(var), np.arctanh(np.clip(corr[..., i, j], -0.999, 0.999))), axis=-1)


FEATURES: dict[str, Feature] = {
    f.__name__: f for f in (std, mav, mav1, mav2, rms, wl, zc, ssc, log_rms, log_std, log_wl, ar4, logcov, logcorr)
}

# Named sets: seed 000's std; LibEMG's Hudgins time-domain set; the default (see docs/sleeve_edge.md).
FEATURE_SETS: dict[str, tuple[str, ...]] = {
    "std": ("std",),
    "hudgins": ("mav", "zc", "ssc", "wl"),
    "mav": ("mav",),
    "logtd": ("log_rms", "log_wl", "zc", "ssc", "ar4"),
}


def resolve(spec: str | tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """A set name or a comma-separated list of feature names -> the feature names."""
    if isinstance(spec, str):
        if spec in FEATURE_SETS:
            return FEATURE_SETS[spec]
        names = tuple(s.strip() for s in spec.split(",") if s.strip())
    else:
        names = tuple(spec)
    unknown = [n for n in names if n not in FEATURES]
    if unknown or not names:
        raise ValueError(f"features: unknown {', '.join(unknown) or '(none given)'}; choose from "
                         f"sets {', '.join(FEATURE_SETS)} or names {', '.join(FEATURES)}")
    return names


def extract(x: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    """Concatenate the named features of a window (or a batch of windows)."""
    return np.concatenate([np.asarray(FEATURES[n](x), dtype=np.float64) for n in names], axis=-1)
