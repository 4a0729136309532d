"""The operator script of the simulated sleeve (YAML; format in /docs/sleeve_edge.md).

vocabulary, optional calibration {seconds_per_gesture, gestures: all | [names], force: [lo, hi]}
and a timeline of segments {gesture, duration_s, force (number or [start, end] ramp),
forearm / upper_arm [roll, pitch, yaw] degrees, note}; omitted fields carry over.
The fields are declared once, as the Structs ScriptDoc / SegmentDoc / CalibrationDoc.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import msgspec
from msgspec import Meta

from protocol.messages import RPY
from protocol.schema import Float, ListOf, Name, Str
from protocol.vocabulary import Vocabulary, load_vocabulary
from protocol.yamlfile import Where, convert, read


class ScriptError(ValueError):
    """A script that cannot be used; the message names the file and the field."""


@dataclass(frozen=True)
class ScriptSegment:
    gesture: int
    duration_s: float
    force: tuple[float, float]          # start, end (a ramp; equal for a constant force)
    forearm: tuple[float, float, float]
    upper_arm: tuple[float, float, float]
    note: str = ""


@dataclass(frozen=True)
class Calibration:
    seconds_per_gesture: float
    gestures: tuple[int, ...]
    force: tuple[float, float]


@dataclass(frozen=True)
class Script:
    vocabulary: Vocabulary
    timeline: tuple[ScriptSegment, ...]
    calibration: Calibration | None = None

    @property
    def duration_s(self) -> float:
        return sum(s.duration_s for s in self.timeline)

    def calibration_timeline(self) -> tuple[ScriptSegment, ...]:
        """Each calibration gesture held in turn, force ramping over the range (seed 000: 6 s each)."""
        c = self.calibration
        if c is None:
            return ()
        first = self.timeline[0] if self.timeline else None
        arm = (first.forearm, first.upper_arm) if first else ((0.0,) * 3, (0.0,) * 3)
        return tuple(ScriptSegment(g, c.seconds_per_gesture, c.force, *arm, note="calibration") for g in c.gestures)


Force = Union[Float(0.0, 1.0), ListOf(Float(0.0, 1.0), 2, 1)]  # a level, or [start, end] of a ramp


class SegmentDoc(msgspec.Struct, forbid_unknown_fields=True):
    """One timeline segment as written; an omitted gesture, force or angle carries over."""

    duration_s: Annotated[float, Meta(gt=0.0, le=86400.0)]
    gesture: Name(64) | None = None
    force: Force | None = None
    forearm: RPY | None = None
    upper_arm: RPY | None = None
    note: Str(1024) = ""


class CalibrationDoc(msgspec.Struct, forbid_unknown_fields=True):
    seconds_per_gesture: Annotated[float, Meta(gt=0.0, le=600.0)] = 6.0
    gestures: Literal["all"] | ListOf(Name(64), 1024, 1) = "all"
    force: Force = (0.3, 1.0)


class ScriptDoc(msgspec.Struct, forbid_unknown_fields=True):
    vocabulary: Name() = "biosleeve16"
    calibration: CalibrationDoc | None = None
    timeline: ListOf(SegmentDoc, 100_000) = []


def _force(v: float | list[float]) -> tuple[float, float]:
    vals = v if isinstance(v, (list, tuple)) else [v]
    return float(vals[0]), float(vals[-1])


def parse(doc: Any, where: str | Where = "script", doc_type: type[ScriptDoc] = ScriptDoc) -> Script:
    """A script document (a dict, e.g. a scenario's operator section) checked and resolved."""
    where = where if isinstance(where, Where) else Where(where, error=ScriptError)
    d = convert(doc, doc_type, where)
    try:
        vocab = load_vocabulary(d.vocabulary)
    except ValueError as e:
        raise where.error(["vocabulary"], str(e)) from None

    def gesture(path: list, name: str) -> int:
        try:
            return vocab.index(name)
        except KeyError as e:
            raise where.error(path, e.args[0]) from None

    cur = {"force": (0.5, 0.5), "forearm": (0.0, 0.0, 0.0), "upper_arm": (0.0, 0.0, 0.0)}
    segs = []
    for i, seg in enumerate(d.timeline):
        if seg.gesture is not None:
            cur["gesture"] = gesture(["timeline", i, "gesture"], seg.gesture)
        elif "gesture" not in cur:
            raise where.error(["timeline", i, "gesture"], "missing")
        if seg.force is not None:
            cur["force"] = _force(seg.force)
        for arm in ("forearm", "upper_arm"):
            if getattr(seg, arm) is not None:
                cur[arm] = getattr(seg, arm)
        segs.append(ScriptSegment(cur["gesture"], seg.duration_s, cur["force"], cur["forearm"], cur["upper_arm"],
                                  seg.note))
        cur["force"] = (cur["force"][1], cur["force"][1])  # a ramp carries over its end value
    cal = None
    if d.calibration is not None:
        c = d.calibration
        idx = tuple(range(len(vocab))) if c.gestures == "all" else tuple(
            gesture(["calibration", "gestures", i], n) for i, n in enumerate(c.gestures))
        cal = Calibration(c.seconds_per_gesture, idx, _force(c.force))
    return Script(vocab, tuple(segs), cal)


def load(path: str | Path) -> Script:
    doc, where = read(path, "operator script", ScriptError)
    return parse(doc, where)


def default_script(vocab_name: str = "biosleeve16") -> Script:
    """A demo: calibration of every gesture, then each gesture held 2 s with rest between."""
    vocab = load_vocabulary(vocab_name)
    timeline = []
    for i, name in enumerate(vocab.names):
        timeline.append({"gesture": vocab.rest, "duration_s": 1.0, "force": 0.5})
        timeline.append({"gesture": name, "duration_s": 2.0, "force": [0.4, 0.9],
                         "forearm": [0, -30 + 4 * i, 0]})
    return parse({"vocabulary": vocab_name, "calibration": {"seconds_per_gesture": 6, "gestures": "all"},
                  "timeline": timeline}, "default script")
