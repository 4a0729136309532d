"""Replay-based checks: run a pure core over a recording offline and compare, message by message.

The core is anything with a step function ``step(key, message) -> [(key, message), ...]``
(a small adapter turns a service's own ``step`` into this shape; see
tests/fleet/test_golden.py). Inputs are the recorded messages on the input
keys in log-time order; the outputs are compared with the recorded messages
on the output keys, per key and in order, field by field on their wire form.
A ``seq`` the core leaves at 0 is stamped by the shell, so it is not compared.
Floats agree when within a relative ``tol`` (default 1e-9): a reordered sum in
a filter changes the last bits, not the behaviour; integers, strings, flags
and array bytes must be equal.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from protocol.messages import Message, decode
from protocol.schema import ProtocolError

from .mcap_read import Recording

Step = Callable[[str, Message], Iterable[tuple[str, Message]]]


@dataclass
class Mismatch:
    key: str
    index: int
    field: str
    recorded: Any
    produced: Any

    def __str__(self) -> str:
        return f"{self.key}[{self.index}].{self.field}: recorded {self.recorded!r}, produced {self.produced!r}"


@dataclass
class CheckReport:
    inputs: int = 0
    undecodable: int = 0
    recorded: dict[str, int] = field(default_factory=dict)
    produced: dict[str, int] = field(default_factory=dict)
    mismatches: list[Mismatch] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.mismatches and sum(self.recorded.values()) > 0

    def describe(self, limit: int = 10) -> str:
        head = (f"{self.inputs} inputs, recorded {self.recorded}, produced {self.produced}, "
                f"{len(self.mismatches)} mismatches")
        return "\n".join([head, *(f"  {m}" for m in self.mismatches[:limit])])


REL_TOL = 1e-9


def _same(a: Any, b: Any, tol: float) -> bool:
    if isinstance(a, float) and isinstance(b, (int, float)) and not isinstance(b, bool):
        return a == b or abs(a - b) <= tol * max(abs(a), abs(b))
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y, tol) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k], tol) for k in a)
    return a == b


def compare(key: str, index: int, recorded: Message, produced: Message, ignore: set[str],
            tol: float) -> list[Mismatch]:
    rec, out = recorded.to_wire(), produced.to_wire()
    skip = set(ignore) | ({"seq"} if produced.seq == 0 else set())
    return [Mismatch(key, index, f, rec.get(f), out.get(f))
            for f in sorted(set(rec) | set(out)) if f not in skip and not _same(rec.get(f), out.get(f), tol)]


def replay_check(path: str, step: Step, inputs: list[str], outputs: list[str],
                 ignore: Iterable[str] = (), tol: float = REL_TOL) -> CheckReport:
    """Step the core over the recorded inputs; compare its outputs with the recorded outputs."""
    report = CheckReport()
    produced: dict[str, list[Message]] = defaultdict(list)
    recorded: dict[str, list[Message]] = defaultdict(list)
    with Recording(path) as rec:
        in_topics = set(rec.topics(inputs))
        out_topics = set(rec.topics(outputs))
        for ch, m in rec.messages(sorted(in_topics | out_topics)):
            try:
                msg = decode(m.data)
            except ProtocolError:
                report.undecodable += 1
                continue
            if ch.topic in out_topics:
                recorded[ch.topic].append(msg)
            if ch.topic in in_topics:
                report.inputs += 1
                for key, out in step(ch.topic, msg):
                    produced[key].append(out)
    report.recorded = {k: len(v) for k, v in sorted(recorded.items())}
    report.produced = {k: len(v) for k, v in sorted(produced.items())}
    for key in sorted(set(recorded) | set(produced)):
        r, p = recorded.get(key, []), produced.get(key, [])
        if len(r) != len(p):
            report.mismatches.append(Mismatch(key, min(len(r), len(p)), "count", len(r), len(p)))
        for i, (a, b) in enumerate(zip(r, p)):
            report.mismatches += compare(key, i, a, b, set(ignore), tol)
    return report
