"""Driving the arm and hand cores with a synthetic clock, as the shell would with real time."""

from __future__ import annotations

import itertools

from protocol.messages import RobotCommand

T0 = 1_000_000_000_000_000_000  # an arbitrary epoch, ns
_seq = itertools.count(1)


def send(core, ctype: str, name: str, **args) -> list:
    cmd = RobotCommand(t_ns=core.now_ns, seq=next(_seq), ctype=ctype, name=name, args=args,
                       source="test", ttl_ms=500, decision_t_ns=core.now_ns)
    return core.handle(cmd, core.now_ns)


def run_until(core, events: tuple, seconds: float) -> list:
    """Step until one of ``events`` is emitted (or ``seconds`` pass); all events seen."""
    seen = []
    for _ in range(int(round(seconds / core.dt))):
        new = core.control_step(core.now_ns + int(round(core.dt * 1e9)))
        seen += new
        if any(e.event in events for e in new):
            break
    return seen


def named(events: list, name: str) -> list:
    return [e for e in events if e.event == name]
