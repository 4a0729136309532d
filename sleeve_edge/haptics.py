"""Operator cues out of the sleeve to a vibration motor driver, as a line protocol.

The interpreter sends :class:`Feedback` cues to ``sleeve/<id>/feedback`` (mode
switches, seed 002 §2.3.3's 0.5 s vibration; grasp force, seed 001; heading
re-zero). The sleeve agent turns every vibration cue into one ASCII line for the
motor driver (``--haptic-out``: ``-`` for stdout, or a file / serial device such
as ``/dev/ttyACM0`` set up with ``stty``)::

    VIB <pwm> <duration_ms> <seq>\n

``pwm`` is the intensity 0..1 scaled to 0..255, ``duration_ms`` how long to
drive the motor, ``seq`` increases by one per line so a driver can see a lost
line. A new line replaces whatever the motor is doing (``VIB 0 0 n`` stops it).
An Arduino reads it with ``Serial.readStringUntil('\\n')`` and ``sscanf``; text
cues (``cue: text``) carry no vibration and give no line.
"""

from __future__ import annotations

import sys
from typing import TextIO

from protocol.messages import Feedback

PWM_MAX = 255


def vib_line(cue: Feedback, seq: int) -> str | None:
    """The driver line for one cue, or None for a cue that does not vibrate."""
    if cue.cue != "vibration":
        return None
    pwm = int(round(min(1.0, max(0.0, cue.intensity)) * PWM_MAX))
    return f"VIB {pwm} {int(round(cue.duration_s * 1000))} {seq}\n"


class HapticOut:
    """Writes vib_line()s to a stream, flushing each (a driver acts on the line at once)."""

    def __init__(self, stream: TextIO):
        self.stream = stream
        self.seq = 0
        self.lines = 0
        self.errors = 0
        self.last = ""

    @classmethod
    def open(cls, target: str) -> HapticOut:
        """``-`` is stdout; anything else a file or a serial device, opened for appending."""
        return cls(sys.stdout if target == "-" else open(target, "a", buffering=1, encoding="ascii"))

    def send(self, cue: Feedback) -> None:
        line = vib_line(cue, self.seq + 1)
        if line is None:
            return
        try:
            self.stream.write(line)
            self.stream.flush()
        except OSError:
            self.errors += 1  # a driver unplugged mid-run: counted in status, the sleeve goes on
            return
        self.seq += 1
        self.lines += 1
        self.last = line.strip()

    def status(self) -> dict:
        return {"lines": self.lines, "errors": self.errors, "last": self.last}
