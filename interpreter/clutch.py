"""The clutch and the other control poses of a command set: engage, disengage, confirm, cancel, take over.

A *pose* is a gesture, optionally under a forearm-pitch condition (seed 000
§IV-C, as the rules). A control pose held for ``debounce_windows`` windows acts
once; while it is held nothing else is commanded, so a pose shadows any rule
with the same gesture and pitch.

The clutch (a motorcycle's, or a surgical robot's foot pedal): while
disengaged no motion command leaves the interpreter, whatever the gestures. Its
state is in the interpreter's status, and each change is cued to the operator.
Engage and disengage may be one pose (it toggles) or two. A set without a
``clutch`` section is always engaged.

``confirm`` (docs/interpreter.md, "Confirmation before autonomy"): SP and PG
commands of the listed types are sent *pending*; the robot shows them in its
state and starts them only on a confirm within ``timeout_ms``. ``cancel`` drops
a pending command and aborts a running procedure or goal. ``take_over`` asks for
the lease of a robot another interpreter holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import msgspec

from protocol.schema import Float, ListOf, Name, OneOf, Str
from protocol.yamlfile import Where

ACTIONS = ("engage", "disengage", "confirm", "cancel", "take_over")
CLUTCH_STATES = ("engaged", "disengaged")
CONFIRMABLE = ("SP", "PG")
Pitch = Float(-90.0, 90.0)


class _Doc(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    pass


def pitch_within(pitch: float | None, above: float | None, at_or_below: float | None) -> bool:
    """A pose's or a rule's pitch condition: above < pitch <= at_or_below, either bound optional;
    no bound matches any pitch (or none), a bound needs a pitch."""
    if above is None and at_or_below is None:
        return True
    if pitch is None:
        return False
    return (above is None or pitch > above) and (at_or_below is None or pitch <= at_or_below)


class Pose(_Doc):
    gesture: Name(64)
    pitch_above: Pitch | None = None
    pitch_at_or_below: Pitch | None = None

    def matches(self, gesture: str, pitch: float | None) -> bool:
        return gesture == self.gesture and pitch_within(pitch, self.pitch_above, self.pitch_at_or_below)

    def describe(self) -> str:
        cond = [f"pitch > {self.pitch_above:g}" if self.pitch_above is not None else "",
                f"pitch <= {self.pitch_at_or_below:g}" if self.pitch_at_or_below is not None else ""]
        return " ".join([self.gesture, *[c for c in cond if c]])


class ClutchDoc(_Doc):
    """``clutch:`` of a command set: one pose for both toggles."""

    engage: Pose
    disengage: Pose
    start: OneOf(CLUTCH_STATES) = "engaged"
    note: Str(4096) = ""


class ConfirmDoc(_Doc):
    """``confirm:`` of a command set: which autonomy waits, for which pose, how long."""

    types: ListOf(OneOf(CONFIRMABLE), 2, 1)
    confirm: Pose
    cancel: Pose | None = None
    timeout_ms: Float(100.0, 60_000.0) = 3000.0
    note: Str(4096) = ""


class LeaseDoc(_Doc):
    """``lease:`` of a command set: the pose that takes a robot over from another operator."""

    take_over: Pose
    note: Str(4096) = ""


@dataclass(frozen=True)
class Controls:
    """A command set's control poses; ``poses`` is (pose, action) in the order they are checked."""

    poses: tuple = ()
    clutch_start: str = "engaged"
    confirm_types: tuple = ()
    confirm_timeout_ms: float = 3000.0

    @property
    def has_clutch(self) -> bool:
        return any(a in ("engage", "disengage") for _p, a in self.poses)

    def action(self, gesture: str, pitch: float | None, engaged: bool) -> str | None:
        """The action a (gesture, pitch) asks for, or None; one pose for both clutch actions toggles."""
        found = [a for p, a in self.poses if p.matches(gesture, pitch)]
        if "engage" in found and "disengage" in found:
            return "disengage" if engaged else "engage"
        return found[0] if found else None

    def pose_of(self, action: str) -> Pose | None:
        return next((p for p, a in self.poses if a == action), None)


class Clutch:
    """Engaged or not; ``step`` records a change and says whether it was one."""

    def __init__(self, controls: Controls):
        self.engaged = controls.clutch_start == "engaged"
        self.blocked = 0            # motion commands held back while disengaged

    @property
    def state(self) -> str:
        return "engaged" if self.engaged else "disengaged"

    def set(self, engaged: bool) -> bool:
        changed = engaged != self.engaged
        self.engaged = engaged
        return changed


def controls(clutch: ClutchDoc | None, confirm: ConfirmDoc | None, lease: LeaseDoc | None,
             names: tuple[str, ...], rest: str, where: Where) -> Controls:
    """A set's control poses, each a gesture of the vocabulary and never rest."""
    poses: list[tuple[Pose, str, list]] = []
    if clutch is not None:
        poses += [(clutch.engage, "engage", ["clutch", "engage"]),
                  (clutch.disengage, "disengage", ["clutch", "disengage"])]
    if confirm is not None:
        poses.append((confirm.confirm, "confirm", ["confirm", "confirm"]))
        if confirm.cancel is not None:
            poses.append((confirm.cancel, "cancel", ["confirm", "cancel"]))
    if lease is not None:
        poses.append((lease.take_over, "take_over", ["lease", "take_over"]))
    for pose, _action, path in poses:
        if pose.gesture not in names:
            raise where.error([*path, "gesture"], f"gesture {pose.gesture!r} is not in the vocabulary "
                                                  f"({', '.join(names)})")
        if pose.gesture == rest:
            raise where.error([*path, "gesture"], f"{rest!r} is rest, which must never act")
    return Controls(tuple((p, a) for p, a, _ in poses), clutch.start if clutch else "engaged",
                    tuple(confirm.types) if confirm else (), confirm.timeout_ms if confirm else 3000.0)
