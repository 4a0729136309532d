"""Pipeline settings and their defaults, shared by the live agent and the offline evaluation.

Why these defaults (docs/sleeve_edge.md has the measurements):
- controller delay = window/2 + (vote - 1) * step/2 + compute must stay <= 125 ms
  (Farrell & Weir 2007). A majority vote adds delay exactly where it hurts, at
  gesture onsets, so vote = 1 and the delay budget goes to the window: 240 ms is
  the longest window that leaves room for the compute (window/2 = 120 ms).
- step 25 ms: a decision every 25 ms (40 Hz, as fast as seed 003's 50 Hz class).
- features: each channel's log-variance, the Fisher z of every channel pair's
  correlation (how channels co-vary) and log waveform length. Logs make force
  a shift rather than a stretch, which suits an RBF kernel. Chosen by
  cross-validation inside the training split (`sleevelink dataset cv`): it is
  within 0.3 points of the log-covariance map (which needs an eigen-
  decomposition per window) at a fraction of the compute, and well ahead of
  std, Hudgins TD and AR sets.
- classifier: RBF SVM on standardised features, as seed 000.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

from .features import resolve
from .filters import FilterSettings


@dataclass(frozen=True)
class Settings:
    window_ms: float = 240.0
    step_ms: float = 25.0
    features: tuple[str, ...] = ("logcorr", "log_wl")
    classifier: str = "svm"
    vote: int = 1
    reject_threshold: float = 0.0
    onset_detect: bool = False
    filter: FilterSettings = field(default_factory=FilterSettings)

    def __post_init__(self) -> None:
        object.__setattr__(self, "features", resolve(self.features))
        if self.window_ms <= 0 or self.step_ms <= 0:
            raise ValueError(f"window {self.window_ms} ms / step {self.step_ms} ms must be positive")
        if self.vote < 1:
            raise ValueError(f"vote {self.vote} must be at least 1")
        if not 0.0 <= self.reject_threshold <= 1.0:
            raise ValueError(f"reject_threshold {self.reject_threshold} must be in 0..1")

    def delay_ms(self, compute_ms: float = 0.0) -> float:
        """Controller delay: window/2 + (vote - 1) * step/2 + compute per window."""
        return self.window_ms / 2 + (self.vote - 1) * self.step_ms / 2 + compute_ms

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["features"] = list(self.features)
        d["filter"]["band_hz"] = list(self.filter.band_hz) if self.filter.band_hz else None
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Settings:
        f = dict(d.get("filter") or {})
        if f.get("band_hz") is not None:
            f["band_hz"] = tuple(f["band_hz"])
        kw = {k: v for k, v in d.items() if k != "filter"}
        kw["features"] = tuple(kw.get("features", cls.features))
        return cls(**kw, filter=FilterSettings(**f))

    def with_(self, **kw: Any) -> Settings:
        return replace(self, **{k: v for k, v in kw.items() if v is not None})


DEFAULTS = Settings()
# One example per gesture (seed 003; `calibrate --one-shot`, `dataset eval --protocol one-shot`):
# - LDA: with a few hundred overlapping windows per class, a pooled-covariance linear model
#   has far less variance than an RBF SVM;
# - onset detection: the windows of an example before the operator has moved look like rest;
#   with 2 s of rest against seven such onsets they outnumber the real rest windows, so they
#   are dropped (with plenty of rest data, as in the standard calibration, they are not).
ONE_SHOT = DEFAULTS.with_(classifier="lda", onset_detect=True)


# A returning user (adaptation.py: earlier sessions plus one repetition a gesture): the log-
# Euclidean map (logcov) in place of log-variance and correlations. Adaptation moves feature rows
# by per-feature shifts and stretches, and in these coordinates the inner returning-user protocol
# (`sleevelink dataset cv PATH --adapt-reps 1 --adapt-folds 3`, training parts only) scores 0.17
# points higher over its three folds (docs/sleeve_edge.md), at 0.01 ms more a window.
RETURNING = DEFAULTS.with_(features=("logcov", "log_wl"))
PRESETS = (DEFAULTS, ONE_SHOT, RETURNING)  # a stored model with one of these is the agent's own


def defaults_for(one_shot: bool, returning: bool = False) -> Settings:
    return ONE_SHOT if one_shot else RETURNING if returning else DEFAULTS
