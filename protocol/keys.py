"""Every key expression of the system, built in one place (DESIGN.md, Zenoh table).

The prefix defaults to ``sleevelink`` and is overridable per deployment
(``--namespace``) so several deployments can share one Zenoh network.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

DEFAULT_NAMESPACE = "sleevelink"
CALIBRATION = "calibration"  # last chunk of a sleeve's JSON calibration report
_ID_RE = re.compile(r"^[A-Za-z0-9_\-\.]+$")


def check_id(value: str, what: str = "id") -> str:
    """An id is one key chunk: no '/', no wildcards, not empty."""
    if not isinstance(value, str) or not _ID_RE.match(value):
        raise ValueError(f"{what} {value!r} must be letters, digits, '_', '-' or '.', and not empty")
    return value


@dataclass(frozen=True)
class KeyParts:
    """``<namespace>/<kind>/<id>/<stream>``: who owns a key and what it carries."""
    namespace: str
    kind: str
    id: str
    stream: str


def parse_key(key: str) -> KeyParts | None:
    """Split a stream key of any namespace (a recording's may not be ours), from the right:
    the last three chunks are kind, id and stream. None for a key with fewer chunks."""
    parts = key.split("/")
    if len(parts) < 4 or not all(parts):
        return None
    return KeyParts("/".join(parts[:-3]), *parts[-3:])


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

    def sleeve_emg_filtered(self, sid: str) -> str:
        """The same EMG through the sleeve's filter (what seed 001's grasp windows)."""
        return self._k("sleeve", sid, "emg_filtered")

    def sleeve_imu(self, sid: str) -> str:
        return self._k("sleeve", sid, "imu")

    def sleeve_gesture(self, sid: str) -> str:
        return self._k("sleeve", sid, "gesture")

    def sleeve_feedback(self, sid: str) -> str:
        return self._k("sleeve", sid, "feedback")

    def sleeve_calibration(self, sid: str) -> str:
        """Queryable on the sleeve agent: start / report a calibration."""
        return self._k("sleeve", sid, "calibrate")

    def sleeve_calibration_report(self, sid: str) -> str:
        """A calibration report put as JSON whenever the sleeve starts using a model (the
        recorder keeps each as an attachment; the interpreter's grasp reads its emg_levels)."""
        return self._k("sleeve", sid, CALIBRATION)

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

    def all_robot_states(self) -> str:
        return self._k("robot", "*", "state")

    def all_robot_cmds(self) -> str:
        return self._k("robot", "*", "cmd")

    # fleet-wide
    def estop(self) -> str:
        return self._k("estop")

    def status(self, kind: str, aid: str) -> str:
        return self._k(kind, aid, "status")

    def alive(self, kind: str, aid: str) -> str:
        return self._k("alive", kind, aid)

    def all(self) -> str:
        return self._k("**")

    def all_of(self, kind: str) -> str:
        """Every key of one agent kind: ``<ns>/<kind>/**``."""
        return self._k(kind, "**")

    def bench(self, *chunks: str) -> str:
        """Keys of benchmarks and probes, outside every agent's streams: ``<ns>/bench/...``."""
        return self._k("bench", *chunks)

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

    def parse(self, key: str) -> KeyParts | None:
        """``<ns>/<kind>/<id>/<stream>`` of this namespace -> its parts, or None for another key."""
        parts = parse_key(key)
        return parts if parts is not None and parts.namespace == self.namespace else None

    def stream_of(self, key: str) -> str | None:
        """The message type name carried on a key (for the recorder, replay and viz)."""
        if key == self.estop():
            return "estop"
        parts = self.parse(key)
        return None if parts is None else STREAM_TYPES.get((parts.kind, parts.stream))


# (agent kind, last key chunk) -> message type name in protocol.messages
STREAM_TYPES = {
    ("sleeve", "emg"): "emg",
    ("sleeve", "emg_filtered"): "emg",
    ("sleeve", "imu"): "imu",
    ("sleeve", "gesture"): "gesture",
    ("sleeve", "feedback"): "feedback",
    ("interpreter", "state"): "interpreter_state",
    ("robot", "cmd"): "robot_cmd",
    ("robot", "state"): "robot_state",
    ("robot", "event"): "robot_event",
    ("robot", "perception"): "perception",
}
