"""Stream health of any sleeve source: gaps, rate drift, flat or saturated channels, lost and back.

A pure core: ``step(t_ns, samples, arrived_ns)`` for every block and
``tick(now_ns)`` whenever the source polls and nothing came. Only the times
handed in are used (the block's first-sample time on the stream's clock and
the time it arrived, both on the project clock), never the wall clock, so a
recorded run replays to the same verdicts.

- gap: a block starts later than the previous block's end by more than
  ``gap_ms`` (samples missing by timestamp); the stream is unhealthy for
  ``hold_ms`` after it, while the filter and the window refill.
- rate drift: samples over the span of their own timestamps in the last
  ``rate_window_s`` against the nominal rate; off by more than
  ``drift_tolerance`` (a board whose clock runs at another rate than it
  declares). Timestamps, not arrival times: a stream that arrives in bursts
  from a busy host keeps its rate.
- flat: a channel whose spread over the last ``channel_window_ms`` is below
  ``flat_level`` (a dead or unplugged electrode, a line cut). The channel checks
  run once per ``check_ms`` of samples, not on every block: a verdict is at
  most that late, and a sleeve of 5 ms blocks does not spend more on watching
  its stream than on decoding it.
- saturated: a channel sitting at its rail for more than
  ``saturation_fraction`` of the window: the window's extreme value, repeated,
  and that extreme at the top of the range the stream has shown so far (at
  least ``rail_fraction`` of the largest magnitude seen on any channel). A
  quantised signal at rest repeats its small extremes too; only a clipped one
  repeats the rail.
- lost: nothing arrived for ``lost_after_ms`` of arrival time; ``back`` when
  samples arrive again (each counted). A loss is not a gap: the sleeve starts
  its pipeline afresh on the samples that come back. Samples taken before the
  loss was declared that arrive after it (held in a stalled inlet or link) are
  not a return: ``late(t_ns, n)`` says so, the sleeve drops them, and they are
  counted (``late_samples``); deciding on them would send stale commands, and
  the real return would then look like a gap.

``reasons()`` is empty when the stream is healthy; the sleeve rejects every
decision while it is not, with the first reason.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class HealthLimits:
    gap_ms: float = 20.0
    hold_ms: float = 300.0
    lost_after_ms: float = 250.0
    rate_window_s: float = 5.0
    drift_tolerance: float = 0.05
    channel_window_ms: float = 250.0
    flat_level: float = 1e-6
    saturation_fraction: float = 0.2
    rail_fraction: float = 0.9
    check_ms: float = 25.0


class StreamHealth:
    def __init__(self, fs: float, n_channels: int, limits: HealthLimits = HealthLimits()):
        self.fs, self.n_channels, self.limits = fs, n_channels, limits
        self.recent = np.zeros((0, n_channels))
        self.keep = max(2, int(round(limits.channel_window_ms * fs / 1000)))
        self.blocks: deque[tuple[int, int]] = deque()  # (t_ns of the first sample, samples)
        self.block_samples = 0                          # samples in self.blocks, kept as they come and go
        self.check_every = max(1, int(round(limits.check_ms * fs / 1000)))
        self.unchecked = 0                              # samples since the channel checks last ran
        self.expected_t_ns: int | None = None
        self.last_arrival_ns: int | None = None
        self.last_t_ns: int | None = None
        self.gap_until_ns = -1
        self.lost = False
        self.lost_at_ns: int | None = None
        self.back_at_ns: int | None = None
        self.counts = {"gaps": 0, "missing_samples": 0, "lost": 0, "back": 0, "late_samples": 0}
        self.flat: list[int] = []
        self.saturated: list[int] = []
        self.rate_hz: float | None = None
        self.peak = 0.0  # the largest magnitude seen on any channel: the stream's range so far

    # -- inputs --------------------------------------------------------------
    def step(self, t_ns: int, samples: np.ndarray, arrived_ns: int) -> bool:
        """One block; returns True when it ends a loss (the stream is back)."""
        lim = self.limits
        n = len(samples)
        back = False
        if self.lost:
            self.lost = False
            self.back_at_ns = arrived_ns
            self.counts["back"] += 1
            self.recent = np.zeros((0, self.n_channels))
            self.blocks.clear()
            self.block_samples = 0
            back = True  # no hold: the sleeve restarts its pipeline (filter settling, a full window)
        elif self.expected_t_ns is not None and t_ns - self.expected_t_ns > lim.gap_ms * 1e6:
            self.counts["gaps"] += 1
            self.counts["missing_samples"] += int(round((t_ns - self.expected_t_ns) * self.fs / 1e9))
            self.gap_until_ns = t_ns + int(lim.hold_ms * 1e6)
        self.expected_t_ns = t_ns + int(round(n * 1e9 / self.fs))
        self.last_t_ns = t_ns + int(round((n - 1) * 1e9 / self.fs)) if n else t_ns
        self.last_arrival_ns = arrived_ns
        if n:
            self.blocks.append((t_ns, n))
            self.block_samples += n
        while self.blocks and t_ns - self.blocks[0][0] > lim.rate_window_s * 1e9:
            self.block_samples -= self.blocks.popleft()[1]
        self._rate()
        if n:
            self.recent = np.concatenate((self.recent, np.asarray(samples, dtype=np.float64)))[-self.keep:]
            self.unchecked += n
            if self.unchecked >= self.check_every:
                self.unchecked = 0
                self._channels()
        return back

    def late(self, t_ns: int, n: int) -> bool:
        """While lost: a block whose last sample was taken before the loss was declared (counted)."""
        if not self.lost or self.lost_at_ns is None or t_ns + (n - 1) * 1e9 / self.fs >= self.lost_at_ns:
            return False
        self.counts["late_samples"] += n
        return True

    def tick(self, now_ns: int) -> bool:
        """Time passes with nothing new; returns True when this declares the stream lost."""
        if self.lost or self.last_arrival_ns is None:
            return False
        if now_ns - self.last_arrival_ns > self.limits.lost_after_ms * 1e6:
            self.lost = True
            self.lost_at_ns = now_ns
            self.counts["lost"] += 1
            self.rate_hz = None
            return True
        return False

    # -- checks --------------------------------------------------------------
    def _rate(self) -> None:
        """Samples from the oldest block's first to the newest block's first, over that time."""
        span = (self.blocks[-1][0] - self.blocks[0][0]) / 1e9 if self.blocks else 0.0
        if span >= min(1.0, self.limits.rate_window_s):
            self.rate_hz = (self.block_samples - self.blocks[-1][1]) / span
        else:
            self.rate_hz = None

    def _channels(self) -> None:
        x = self.recent
        if len(x) < self.keep:
            self.flat, self.saturated = [], []
            return
        lim = self.limits
        hi, lo = x.max(axis=0), x.min(axis=0)
        spread = hi - lo
        self.peak = max(self.peak, float(np.abs(x).max()))
        self.flat = [int(c) for c in np.flatnonzero(spread < lim.flat_level)]
        rail = lim.rail_fraction * self.peak
        at_hi = (x == hi).mean(axis=0) * (hi >= rail)
        at_lo = (x == lo).mean(axis=0) * (-lo >= rail)
        sat = (np.maximum(at_hi, at_lo) > lim.saturation_fraction) & (spread >= lim.flat_level)
        self.saturated = [int(c) for c in np.flatnonzero(sat)]

    def drift(self) -> float | None:
        return None if self.rate_hz is None else self.rate_hz / self.fs - 1.0

    def reasons(self, t_ns: int | None = None) -> list[str]:
        """Why the stream is unhealthy at stream time t_ns (default: its last sample); [] if healthy."""
        t = self.last_t_ns if t_ns is None else t_ns
        out = []
        if self.lost:
            out.append("stream_lost")
        if t is not None and t < self.gap_until_ns:
            out.append("gap")
        d = self.drift()
        if d is not None and abs(d) > self.limits.drift_tolerance:
            out.append("rate_drift")
        if self.flat:
            out.append("flat_channel:" + ",".join(map(str, self.flat)))
        if self.saturated:
            out.append("saturated_channel:" + ",".join(map(str, self.saturated)))
        return out

    def status(self) -> dict[str, Any]:
        reasons = self.reasons()
        d = self.drift()
        return {
            "state": "lost" if self.lost else ("ok" if not reasons else "unhealthy"),
            "reasons": reasons, "measured_rate_hz": None if self.rate_hz is None else round(self.rate_hz, 2),
            "nominal_rate_hz": self.fs, "rate_drift": None if d is None else round(d, 4),
            "flat_channels": self.flat, "saturated_channels": self.saturated,
            "last_sample_t_ns": self.last_t_ns, "last_arrival_ns": self.last_arrival_ns,
            "lost_at_ns": self.lost_at_ns, "back_at_ns": self.back_at_ns, **self.counts,
        }
