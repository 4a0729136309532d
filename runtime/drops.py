"""Samples a receiver never got on a stream that may drop them (protocol/qos.py): counted per key.

A publisher numbers its messages 1, 2, 3, ... (``seq``). On a key whose congestion
control is ``drop``, a jump from seq n to n + k means k - 1 samples were dropped on
the way; a seq that goes back means the publisher restarted (or, rarely, a sample
came out of order) and counting starts again from it. Status shows
``dropped_by_key`` so a thinned stream is visible while it happens, and the
recorder's count says where a recording is thinner.
"""

from __future__ import annotations

from collections import defaultdict

from protocol.keys import Keys
from protocol.qos import counts_drops


class DropCounter:
    def __init__(self, keys: Keys):
        self.keys = keys
        self.last_seq: dict[str, int] = {}
        self.dropped: dict[str, int] = defaultdict(int)
        self._watched: dict[str, bool] = {}

    def watched(self, key: str) -> bool:
        w = self._watched.get(key)
        if w is None:
            w = self._watched[key] = counts_drops(self.keys.stream_of(key))
        return w

    def note(self, key: str, seq: int) -> None:
        """One sample of ``key`` with sequence number ``seq`` arrived."""
        if seq <= 0 or not self.watched(key):
            return
        last = self.last_seq.get(key)
        if last is not None and seq > last + 1:
            self.dropped[key] += seq - last - 1
        self.last_seq[key] = seq

    def by_key(self) -> dict[str, int]:
        return {k: n for k, n in self.dropped.items() if n}

    def total(self) -> int:
        return sum(self.dropped.values())
