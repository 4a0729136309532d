"""Logging set-up with rate limiting so a flood of bad messages cannot flood the log."""

from __future__ import annotations

import logging
import os
import sys
import time


def setup_logging(level: str | None = None) -> None:
    level = (level or os.environ.get("SLEEVELINK_LOG", "INFO")).upper()
    logging.basicConfig(
        level=getattr(logging, level, logging.INFO),
        stream=sys.stderr,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )


class RateLimitedLog:
    """Log each distinct key at most once per ``period_s``; say how many were held back."""

    def __init__(self, logger: logging.Logger, period_s: float = 5.0):
        self.logger = logger
        self.period_s = period_s
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}

    def warning(self, key: str, msg: str) -> bool:
        now = time.monotonic()
        last = self._last.get(key)
        if last is not None and now - last < self.period_s:
            self._held[key] = self._held.get(key, 0) + 1
            return False
        held = self._held.pop(key, 0)
        self._last[key] = now
        suffix = f" ({held} more like this held back)" if held else ""
        self.logger.warning("%s%s", msg, suffix)
        return True
