"""The operator script of the simulated sleeve (YAML; format in /docs/sleeve_edge.md).

vocabulary, optional calibration {seconds_per_gesture, gestures: all | [names], force: [lo, hi]}
and a timeline of segments {gesture, duration_s, force (number or [start, end] ramp),
forearm / upper_arm [roll, pitch, yaw] degrees, note}; omitted fields carry over.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from protocol.messages import PITCH, ROLL_YAW
from protocol.vocabulary import Vocabulary, load_vocabulary
from protocol.yamlfile import YamlFileError, read_yaml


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


def _angles(where: str, v: Any) -> tuple[float, float, float]:
    if not isinstance(v, (list, tuple)) or len(v) != 3 or not all(isinstance(x, (int, float)) for x in v):
        raise ScriptError(f"{where}: expected [roll, pitch, yaw] in degrees, got {v!r}")
    roll, pitch, yaw = (float(x) for x in v)
    for name, x, (lo, hi) in (("roll", roll, ROLL_YAW), ("pitch", pitch, PITCH), ("yaw", yaw, ROLL_YAW)):
        if not lo <= x <= hi:
            raise ScriptError(f"{where}: {name} {x} out of range [{lo}, {hi}] degrees")
    return roll, pitch, yaw


def _force(where: str, v: Any) -> tuple[float, float]:
    vals = list(v) if isinstance(v, (list, tuple)) else [v]
    if len(vals) not in (1, 2) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in vals):
        raise ScriptError(f"{where}: expected a number or [start, end] in 0..1, got {v!r}")
    if not all(0.0 <= x <= 1.0 for x in vals):
        raise ScriptError(f"{where}: {v!r} out of range 0..1")
    return float(vals[0]), float(vals[-1])


def parse(doc: Any, where: str = "script") -> Script:
    if not isinstance(doc, dict):
        raise ScriptError(f"{where}: expected a map with vocabulary and timeline")
    try:
        vocab = load_vocabulary(str(doc.get("vocabulary", "biosleeve16")))
    except ValueError as e:
        raise ScriptError(f"{where}: vocabulary: {e}") from None

    def gesture(w: str, name: Any) -> int:
        try:
            return vocab.index(str(name))
        except KeyError as e:
            raise ScriptError(f"{w}: {e.args[0]}") from None

    timeline = doc.get("timeline", [])
    if not isinstance(timeline, list):
        raise ScriptError(f"{where}: timeline: expected a list of segments")
    cur = {"force": (0.5, 0.5), "forearm": (0.0, 0.0, 0.0), "upper_arm": (0.0, 0.0, 0.0)}
    segs = []
    for i, seg in enumerate(timeline):
        w = f"{where}: timeline[{i}]"
        if not isinstance(seg, dict):
            raise ScriptError(f"{w}: expected a map")
        if "gesture" not in seg and "gesture" not in cur:
            raise ScriptError(f"{w}: gesture: missing")
        if "gesture" in seg:
            cur["gesture"] = gesture(f"{w}.gesture", seg["gesture"])
        d = seg.get("duration_s")
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not 0 < d <= 86400:
            raise ScriptError(f"{w}.duration_s: expected seconds > 0, got {d!r}")
        if "force" in seg:
            cur["force"] = _force(f"{w}.force", seg["force"])
        for arm in ("forearm", "upper_arm"):
            if arm in seg:
                cur[arm] = _angles(f"{w}.{arm}", seg[arm])
        segs.append(ScriptSegment(cur["gesture"], float(d), cur["force"], cur["forearm"], cur["upper_arm"],
                                  str(seg.get("note", ""))))
        if len(cur["force"]) == 2:  # a ramp carries over its end value
            cur["force"] = (cur["force"][1], cur["force"][1])
    cal = None
    if doc.get("calibration") is not None:
        c = doc["calibration"]
        w = f"{where}: calibration"
        if not isinstance(c, dict):
            raise ScriptError(f"{w}: expected a map")
        secs = c.get("seconds_per_gesture", 6)
        if isinstance(secs, bool) or not isinstance(secs, (int, float)) or not 0 < secs <= 600:
            raise ScriptError(f"{w}.seconds_per_gesture: expected seconds > 0, got {secs!r}")
        g = c.get("gestures", "all")
        if g == "all":
            idx = tuple(range(len(vocab)))
        elif isinstance(g, list) and g:
            idx = tuple(gesture(f"{w}.gestures", n) for n in g)
        else:
            raise ScriptError(f"{w}.gestures: expected 'all' or a list of gesture names")
        cal = Calibration(float(secs), idx, _force(f"{w}.force", c.get("force", [0.3, 1.0])))
    return Script(vocab, tuple(segs), cal)


def load(path: str | Path) -> Script:
    path = Path(path)
    try:
        doc = read_yaml(path, "operator script")
    except YamlFileError as e:
        raise ScriptError(str(e)) from None
    return parse(doc, str(path))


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
