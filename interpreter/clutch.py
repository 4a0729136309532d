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

from .yamlnode import Node

ACTIONS = ("engage", "disengage", "confirm", "cancel", "take_over")
CLUTCH_STATES = ("engaged", "disengaged")
CONFIRMABLE = ("SP", "PG")


@dataclass(frozen=True)
class Pose:
    gesture: str
    pitch_above: float | None = None
    pitch_at_or_below: float | None = None

    def matches(self, gesture: str, pitch: float | None) -> bool:
        if gesture != self.gesture:
            return False
        if self.pitch_above is None and self.pitch_at_or_below is None:
            return True
        if pitch is None:
            return False
        if self.pitch_above is not None and not pitch > self.pitch_above:
            return False
        return self.pitch_at_or_below is None or pitch <= self.pitch_at_or_below

    def describe(self) -> str:
        cond = [f"pitch > {self.pitch_above:g}" if self.pitch_above is not None else "",
                f"pitch <= {self.pitch_at_or_below:g}" if self.pitch_at_or_below is not None else ""]
        return " ".join([self.gesture, *[c for c in cond if c]])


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


def parse_pose(n: Node, names: tuple[str, ...], rest: str) -> Pose:
    n.mapping(("gesture", "pitch_above", "pitch_at_or_below"))
    g = n.req("gesture")
    if g.raw not in names:
        raise g.error(f"gesture {g.raw!r} is not in the vocabulary ({', '.join(names)})")
    if g.raw == rest:
        raise g.error(f"{rest!r} is rest, which must never act")
    above = n.child("pitch_above").number(-90.0, 90.0) if n.opt("pitch_above") is not None else None
    below = n.child("pitch_at_or_below").number(-90.0, 90.0) if n.opt("pitch_at_or_below") is not None else None
    return Pose(g.raw, above, below)


def parse_controls(clutch: Node | None, confirm: Node | None, lease: Node | None, names: tuple[str, ...],
                   rest: str) -> Controls:
    poses: list[tuple[Pose, str]] = []
    start = "engaged"
    types: tuple = ()
    timeout = Controls.confirm_timeout_ms
    if clutch is not None:
        clutch.mapping(("engage", "disengage", "start", "note"))
        poses.append((parse_pose(clutch.req("engage"), names, rest), "engage"))
        poses.append((parse_pose(clutch.req("disengage"), names, rest), "disengage"))
        start = clutch.child("start").string(CLUTCH_STATES) if clutch.opt("start") is not None else start
    if confirm is not None:
        confirm.mapping(("types", "confirm", "cancel", "timeout_ms", "note"))
        tnode = confirm.req("types")
        types = tuple(t.string(CONFIRMABLE) for t in tnode.seq())
        if not types:
            raise tnode.error(f"list the command types that wait for a confirm ({', '.join(CONFIRMABLE)})")
        poses.append((parse_pose(confirm.req("confirm"), names, rest), "confirm"))
        if confirm.opt("cancel") is not None:
            poses.append((parse_pose(confirm.child("cancel"), names, rest), "cancel"))
        if confirm.opt("timeout_ms") is not None:
            timeout = confirm.child("timeout_ms").number(100.0, 60_000.0)
    if lease is not None:
        lease.mapping(("take_over", "note"))
        poses.append((parse_pose(lease.req("take_over"), names, rest), "take_over"))
    return Controls(tuple(poses), start, types, timeout)
