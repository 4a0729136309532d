"""The one shape a latency or timing summary takes in status replies, reports and benches."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import psutil


def percentiles(values: Iterable[float], digits: int = 3) -> dict[str, float | int | None]:
    """``{n, p50, p95, p99, max}`` of the values (numpy's linear interpolation), rounded to
    ``digits``; the unit is the caller's key's (``latency_ms``). No values: n 0 and None each."""
    a = np.asarray(list(values) if not isinstance(values, np.ndarray) else values, dtype=float)
    if a.size == 0:
        return {"n": 0, "p50": None, "p95": None, "p99": None, "max": None}
    p50, p95, p99 = np.percentile(a, [50, 95, 99])
    return {"n": int(a.size), "p50": round(float(p50), digits), "p95": round(float(p95), digits),
            "p99": round(float(p99), digits), "max": round(float(a.max()), digits)}


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds a process has used so far (for a bench's CPU share)."""
    t = psutil.Process(pid).cpu_times()
    return t.user + t.system
