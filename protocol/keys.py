"""Every key expression of the system, built in one place (DESIGN.md, Zenoh table).

The prefix defaults to ``sleevelink`` and is overridable per deployment
(``--namespace``) so several deployments can share one Zenoh network.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

DEFAULT_NAMESPACE = "sleevelink"
AGENT_KINDS = ("sleeve", "interpreter", "robot", "camera", "recorder", "router", "replay", "viz", "test")
_ID_RE = re.compile(r"^[A-Za-z0-9_\-\.]+$")


def check_id(value: str, what: str = "id") -> str:
    """An id is one key chunk: no '/', no wildcards, not empty."""
    if not isinstance(value, str) or not _ID_RE.match(value):
        raise ValueError(f"{what} {value!r} must be letters, digits, '_', '-' or '.', and not empty")
    return value


@dataclass(frozen=True)
class Keys:
    namespace: str = DEFAULT_NAMESPACE

    def __post_init__(self) -> None:
        parts = self.namespace.split("/")
        for part in parts:
            check_id(part, "namespace")

    def _k(self, *chunks: str) -> str:
        return "/".join((self.namespace, *chunks))

    # sleeve
    def sleeve_emg(self, sid: str) -> str:
        return self._k("sleeve", sid, "emg")

    def sleeve_imu(self, sid: str) -> str:
        return self._k("sleeve", sid, "imu")

    def sleeve_gesture(self, sid: str) -> str:
        return self._k("sleeve", sid, "gesture")

    def sleeve_feedback(self, sid: str) -> str:
        return self._k("sleeve", sid, "feedback")

    def sleeve_calibration(self, sid: str) -> str:
        """Queryable on the sleeve agent: start / report a calibration."""
        return self._k("sleeve", sid, "calibrate")

    # interpreter
    def interpreter_state(self, iid: str) -> str:
        return self._k("interpreter", iid, "state")

    # robots
    def robot_cmd(self, rid: str) -> str:
        return self._k("robot", rid, "cmd")

    def robot_state(self, rid: str) -> str:
        return self._k("robot", rid, "state")

    def robot_event(self, rid: str) -> str:
        return self._k("robot", rid, "event")

    def robot_perception(self, rid: str) -> str:
        return self._k("robot", rid, "perception")

    # fleet-wide
    def estop(self) -> str:
        return self._k("estop")

    def status(self, kind: str, aid: str) -> str:
        return self._k(kind, aid, "status")

    def alive(self, kind: str, aid: str) -> str:
        return self._k("alive", kind, aid)

    def all(self) -> str:
        return self._k("**")

    def all_status(self) -> str:
        return self._k("**", "status")

    def all_alive(self) -> str:
        return self._k("alive", "**")

    def parse_alive(self, key: str) -> tuple[str, str] | None:
        """``<ns>/alive/<kind>/<id>`` -> (kind, id), or None for another key."""
        prefix = self._k("alive") + "/"
        if not key.startswith(prefix):
            return None
        rest = key[len(prefix):].split("/")
        return (rest[0], rest[1]) if len(rest) == 2 else None

    def stream_of(self, key: str) -> str | None:
        """The message type name carried on a key (for the recorder, replay and viz)."""
        if not key.startswith(self.namespace + "/"):
            return None
        parts = key[len(self.namespace) + 1:].split("/")
        if parts == ["estop"]:
            return "estop"
        if len(parts) == 3 and parts[0] in ("sleeve", "interpreter", "robot"):
            return STREAM_TYPES.get((parts[0], parts[2]))
        return None


# (agent kind, last key chunk) -> message type name in protocol.messages
STREAM_TYPES = {
    ("sleeve", "emg"): "emg",
    ("sleeve", "imu"): "imu",
    ("sleeve", "gesture"): "gesture",
    ("sleeve", "feedback"): "feedback",
    ("interpreter", "state"): "interpreter_state",
    ("robot", "cmd"): "robot_cmd",
    ("robot", "state"): "robot_state",
    ("robot", "event"): "robot_event",
    ("robot", "perception"): "perception",
}
