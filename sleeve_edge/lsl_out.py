"""`sleeve --lsl-out`: gesture decisions and feedback cues out over LSL as well as Zenoh.

Two irregular-rate string streams, one JSON object a sample, so LabRecorder
writes them into the same XDF file as the EMG (the field's habit) and a
driver for a real haptic device can subscribe to the cues:

- ``sleevelink-<id>-gestures`` (type ``Gestures``): class, index, confidence,
  rejected, reason, force rho and rho_norm, model id; stamped with the
  window's end.
- ``sleevelink-<id>-feedback`` (type ``Feedback``): the interpreter's cues to
  the operator (cue, intensity, duration_s, text); stamped when they came.

Stamps are on LSL's clock: the project's ``t_ns`` less the offset between the
two clocks, measured once (sources/lsl.py), so they line up with the EMG.
"""

from __future__ import annotations

import json

from protocol.messages import Feedback, GestureDecision

from .sources.lsl import _pylsl, clock_offset_ns

DECISION_FIELDS = ("class_name", "class_index", "confidence", "rejected", "reason", "rho", "rho_norm", "model_id")
FEEDBACK_FIELDS = ("cue", "intensity", "duration_s", "text")


class LslOut:
    def __init__(self, sleeve_id: str):
        pylsl = _pylsl()

        def outlet(what: str, kind: str):
            info = pylsl.StreamInfo(f"sleevelink-{sleeve_id}-{what}", kind, 1, pylsl.IRREGULAR_RATE,
                                    "string", f"sleevelink-{sleeve_id}-{what}")
            info.desc().append_child_value("manufacturer", "sleevelink")
            return pylsl.StreamOutlet(info)

        self.decisions = outlet("gestures", "Gestures")
        self.cues = outlet("feedback", "Feedback")
        self.offset_ns = clock_offset_ns()
        self.sent = {"gestures": 0, "feedback": 0}

    def _stamp(self, t_ns: int) -> float:
        return (t_ns - self.offset_ns) / 1e9

    def decision(self, d: GestureDecision) -> None:
        self.decisions.push_sample([json.dumps({k: getattr(d, k) for k in DECISION_FIELDS})], self._stamp(d.t_ns))
        self.sent["gestures"] += 1

    def feedback(self, m: Feedback, t_ns: int) -> None:
        self.cues.push_sample([json.dumps({k: getattr(m, k) for k in FEEDBACK_FIELDS})], self._stamp(t_ns))
        self.sent["feedback"] += 1
