"""Intent filter: which gesture the operator means, from a stream of per-window decisions.

A classifier that decides every 25 ms is wrong most often where the operator is
between two gestures: at onsets, at releases and in the rests between them. The
filter sits between the sleeve's decisions and the command rules, and turns the
decided gesture into the *intended* one:

- confidence gate: a window below ``min_confidence`` (the safety section) or below
  its class's own threshold (``class_min_confidence``) is uncertain;
- force gate: a gesture window whose normalised force (seed 000 eq. 1's rho within
  the class's calibrated rho_min..rho_max, so it is per user) is below ``min_force``
  is uncertain: the muscles are barely active, as between two gestures;
- onset confirmation: a new gesture starts only when ``onset_k`` of the last
  ``onset_n`` certain windows agree on it; releasing to rest is never delayed
  (stopping is the safe side);
- hold-last latch (seed 001 §V keeps the last valid state on invalid input): an
  uncertain window inside a held gesture keeps it for up to ``hold_ms``, so a
  single doubtful window does not stop and restart the robot.

The defaults come from ``sleevelink dataset eval --protocol stream`` on
myo-readings (docs/interpreter.md, "Intent safety" has the trade-off curve).
"""

from __future__ import annotations

from collections import deque

import msgspec

from protocol.schema import Float, Int, Name, Str
from protocol.yamlfile import Where


class IntentConfig(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """The ``intent:`` section of a command-set file (docs/interpreter.md)."""

    class_min_confidence: dict[Name(64), Float(0.0, 1.0)] = {}  # gesture -> threshold, above the global one
    min_force: Float(0.0, 1.0) = 0.0          # rho_norm below it: uncertain (never for rest)
    onset_k: Int(1, 100) = 1                  # certain windows that must agree on a new gesture ...
    onset_n: Int(1, 100) = 1                  # ... among the last onset_n
    hold_ms: Float(0.0, 10_000.0) = 0.0       # hold-last latch over uncertain windows
    note: Str(4096) = ""

    def threshold(self, gesture: str, global_min: float) -> float:
        return max(global_min, self.class_min_confidence.get(gesture, 0.0))


def check_intent(c: IntentConfig, names: tuple[str, ...], where: Where) -> IntentConfig:
    """What the schema cannot say: k within n, and gestures of the vocabulary."""
    if c.onset_k > c.onset_n:
        raise where.error(["onset_k"], f"onset_k {c.onset_k} cannot exceed onset_n {c.onset_n}")
    for g in c.class_min_confidence:
        if g not in names:
            raise where.error(["class_min_confidence", g], f"gesture {g!r} is not in the vocabulary "
                                                            f"({', '.join(names)})")
    return c


class IntentFilter:
    """step(gesture, confidence, rejected, t_ns) -> the intended gesture (rest when unsure)."""

    def __init__(self, cfg: IntentConfig, rest: str, min_confidence: float = 0.0):
        self.cfg = cfg
        self.rest = rest
        self.min_confidence = min_confidence
        self.recent: deque[str] = deque(maxlen=cfg.onset_n)
        self.current = rest
        self.last_sure_ns = -1
        self.counts = {"uncertain": 0, "held": 0, "unconfirmed": 0}

    def reset(self) -> None:
        self.recent.clear()
        self.current = self.rest

    def step(self, gesture: str, confidence: float, rejected: bool, t_ns: int, force: float = 1.0) -> str:
        cfg = self.cfg
        weak = gesture != self.rest and force < cfg.min_force
        if rejected or weak or confidence < cfg.threshold(gesture, self.min_confidence):
            self.counts["uncertain"] += 1
            self.recent.append(self.rest)
            if (self.current != self.rest and cfg.hold_ms > 0
                    and t_ns - self.last_sure_ns <= cfg.hold_ms * 1e6):
                self.counts["held"] += 1
                return self.current
            self.current = self.rest
            return self.rest
        self.recent.append(gesture)
        self.last_sure_ns = t_ns
        if gesture == self.rest or gesture == self.current:
            self.current = gesture
            return gesture
        if sum(g == gesture for g in self.recent) >= cfg.onset_k:
            self.current = gesture
            return gesture
        self.counts["unconfirmed"] += 1
        self.current = self.rest  # between two gestures: nothing, until the new one is confirmed
        return self.rest

    def status(self) -> dict:
        return {"onset": f"{self.cfg.onset_k} of {self.cfg.onset_n}", "hold_ms": self.cfg.hold_ms,
                "min_force": self.cfg.min_force,
                "class_min_confidence": dict(self.cfg.class_min_confidence), **self.counts}
