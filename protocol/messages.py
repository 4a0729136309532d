"""One message type for every stream of DESIGN.md's key table, and their msgpack codec.

Every message is a msgpack map ``{"type", "v", "seq", "t_ns", ...fields}``:
``v`` is the schema version, ``seq`` the publisher's sequence number and
``t_ns`` the source's timestamp in nanoseconds. Decoding checks every field's
type, shape and range and raises :class:`ProtocolError` naming the field.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

import msgpack
import numpy as np

from .schema import (
    Array, Bool, Float, FloatList, Int, Map, Optional, ProtocolError, Str, Struct, Vec,
    encode_array, spec,
)

SCHEMA_VERSION = 1
MAX_PAYLOAD = 16 * 1024 * 1024
ROBOT_KINDS = ("rover", "arm", "hand")
COMMAND_TYPES = ("MM", "VJ", "SP", "PG", "CS", "FSM", "STOP")
# Stored procedures every robot understands the name of (each robot runs its own subset).
PROCEDURES = (
    "u_turn", "turn_left_90", "turn_right_90", "straight", "dance", "stop",
    "scan", "put_down", "home", "grasp_a", "grasp_b", "open", "close",
)
EVENTS = (
    "guard_tripped", "guard_cleared", "deadman", "estop", "estop_cleared",
    "procedure_started", "procedure_done", "procedure_failed",
    "goal_accepted", "goal_progress", "goal_reached", "goal_failed",
    "grasp_result", "placed", "cmd_rejected", "contact", "mode",
)
# Degrees, as the papers state arm angles (seed 000 §III, §IV-C).
ROLL_YAW = (-180.0, 180.0)
PITCH = (-90.0, 90.0)
_RPY_LO = (ROLL_YAW[0], PITCH[0], ROLL_YAW[0])
_RPY_HI = (ROLL_YAW[1], PITCH[1], ROLL_YAW[1])


@dataclass(kw_only=True)
class Message:
    TYPE: ClassVar[str] = ""
    seq: int = spec(Int(0), 0)
    t_ns: int = spec(Int(0), 0)

    def to_wire(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": self.TYPE, "v": SCHEMA_VERSION}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = encode_array(v) if isinstance(v, np.ndarray) else _plain(v)
        return out

    @classmethod
    def from_wire(cls, m: dict[str, Any]) -> "Message":
        kw = {}
        for f in dataclasses.fields(cls):
            s = f.metadata["spec"]
            name = f"{cls.TYPE}.{f.name}"
            if f.name not in m:
                if isinstance(s, Optional):
                    kw[f.name] = s.default
                    continue
                raise ProtocolError(f"{name}: missing")
            kw[f.name] = s.check(name, m[f.name])
        msg = cls(**kw)
        msg.validate()
        return msg

    def validate(self) -> None:
        """Cross-field checks; single fields are checked by their specs."""


def _plain(v: Any) -> Any:
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    if isinstance(v, list):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, np.generic):
        return v.item()
    return v


@dataclass(kw_only=True)
class EmgBlock(Message):
    """Raw EMG: ``samples`` is (n_samples, n_channels); t_ns is the first sample's time."""

    TYPE: ClassVar[str] = "emg"
    fs: float = spec(Float(1.0, 100_000.0), 1000.0)
    samples: np.ndarray = spec(Array(ndim=2), default_factory=lambda: np.zeros((0, 1), np.float32))
    label: int = spec(Optional(Int(-1, 1000), -1), -1)  # ground truth when a dataset or script knows it

    def validate(self) -> None:
        if self.samples.shape[1] < 1 or self.samples.shape[1] > 256:
            raise ProtocolError(f"emg.samples: {self.samples.shape[1]} channels, expected 1..256")


@dataclass(kw_only=True)
class ImuSample(Message):
    """Forearm and upper-arm roll, pitch, yaw in degrees."""

    TYPE: ClassVar[str] = "imu"
    forearm: tuple = spec(Vec(3, _RPY_LO, _RPY_HI), (0.0, 0.0, 0.0))
    upper_arm: tuple = spec(Vec(3, _RPY_LO, _RPY_HI), (0.0, 0.0, 0.0))


@dataclass(kw_only=True)
class GestureDecision(Message):
    """One on-device decision per window; t_ns is the window's end."""

    TYPE: ClassVar[str] = "gesture"
    class_name: str = spec(Str(max_len=64), "rest")
    class_index: int = spec(Int(-1, 1000), 0)
    confidence: float = spec(Float(0.0, 1.0), 1.0)
    rejected: bool = spec(Bool(), False)
    rho: float = spec(Float(0.0), 0.0)  # force, seed 000 eq. 1: rho = ||x||
    rho_norm: float = spec(Float(0.0, 1.0), 0.0)
    # this class's calibrated force range (seed 000 eq. 1); 0, 0 when the sleeve has none
    rho_min: float = spec(Optional(Float(0.0), 0.0), 0.0)
    rho_max: float = spec(Optional(Float(0.0), 0.0), 0.0)
    pitch_bin: int = spec(Int(-1, 64), -1)
    window_ms: float = spec(Float(1.0, 10_000.0), 200.0)
    model_id: str = spec(Str(max_len=128), "")
    label: int = spec(Optional(Int(-1, 1000), -1), -1)  # ground truth, when the source knows it
    # why a rejected decision was rejected: "" (unsure), "stream_lost", "gap", "flat_channel:3", ...
    reason: str = spec(Optional(Str(max_len=128), ""), "")


@dataclass(kw_only=True)
class Feedback(Message):
    """A haptic or visual cue to the operator."""

    TYPE: ClassVar[str] = "feedback"
    cue: str = spec(Str(("vibration", "visual", "text")), "text")
    intensity: float = spec(Float(0.0, 1.0), 0.0)
    duration_s: float = spec(Float(0.0, 60.0), 0.0)
    text: str = spec(Str(max_len=1024), "")


@dataclass(kw_only=True)
class InterpreterState(Message):
    TYPE: ClassVar[str] = "interpreter_state"
    sleeve: str = spec(Str(max_len=128), "")
    command_set: str = spec(Str(max_len=128), "")
    selected_robot: str = spec(Str(max_len=128), "")
    fsm_state: str = spec(Str(max_len=64), "")
    last_command: dict = spec(Map(), default_factory=dict)


@dataclass(kw_only=True)
class RobotCommand(Message):
    """A typed command for one robot.

    ``ctype`` is the autonomy level (MM, VJ, SP, PG, FSM, STOP), ``name`` says
    which command of that type, ``args`` its arguments (see COMMAND_ARGS).
    ``ttl_ms`` bounds its life; ``decision_t_ns`` is the window end of the
    gesture that caused it, so a robot can report decision-to-actuation latency.
    """

    TYPE: ClassVar[str] = "robot_cmd"
    ctype: str = spec(Str(COMMAND_TYPES), "STOP")
    name: str = spec(Str(max_len=64), "stop")
    args: dict = spec(Map(), default_factory=dict)
    ttl_ms: int = spec(Int(1, 600_000), 500)
    source: str = spec(Str(max_len=128), "")
    decision_t_ns: int = spec(Int(0), 0)

    def validate(self) -> None:
        required = COMMAND_ARGS.get((self.ctype, self.name))
        if required is None:
            if self.ctype == "SP" and self.name in PROCEDURES:
                return
            raise ProtocolError(f"robot_cmd.name: {self.name!r} is not a {self.ctype} command")
        for arg, s in required.items():
            if arg not in self.args:
                raise ProtocolError(f"robot_cmd.args.{arg}: missing for {self.ctype} {self.name}")
            self.args[arg] = s.check(f"robot_cmd.args.{arg}", list(self.args[arg])
                                     if isinstance(self.args[arg], tuple) else self.args[arg])


# (ctype, name) -> required args and their specs. Units: m, m/s, rad, rad/s, closure 0..1.
COMMAND_ARGS: dict[tuple[str, str], dict[str, Any]] = {
    ("VJ", "drive"): {"linear": Float(-5.0, 5.0), "angular": Float(-10.0, 10.0)},
    ("VJ", "stop"): {},
    ("MM", "ee"): {"position": Vec(3, -10.0, 10.0)},
    ("MM", "fingers"): {"closure": Vec(4, 0.0, 1.0)},  # fingers 1, 2, 3, 4-5 grouped
    ("MM", "gripper"): {"closure": Float(0.0, 1.0)},
    ("PG", "goal"): {"position": Vec(3, -1000.0, 1000.0)},
    ("PG", "pick"): {"object_id": Str(max_len=64)},
    ("FSM", "delta"): {"dp": Vec(3, -1.0, 1.0), "drot": Vec(3, -3.2, 3.2)},
    ("FSM", "gripper"): {"closure": Float(0.0, 1.0)},
    ("STOP", "stop"): {},
}


@dataclass(kw_only=True)
class RobotState(Message):
    """Pose is (x, y, z, roll, pitch, yaw) in m and rad in the robot's world frame."""

    TYPE: ClassVar[str] = "robot_state"
    kind: str = spec(Str(ROBOT_KINDS), "rover")
    mode: str = spec(Str(max_len=64), "idle")
    pose: tuple = spec(Vec(6, -1e4, 1e4), (0.0,) * 6)
    joints: tuple = spec(FloatList(64), ())
    velocity: tuple = spec(Vec(2, -100.0, 100.0), (0.0, 0.0))
    guard: str = spec(Str(max_len=128), "ok")
    estop: bool = spec(Bool(), False)
    last_cmd_seq: int = spec(Int(-1), -1)
    applied_decision_t_ns: int = spec(Int(0), 0)
    applied_t_ns: int = spec(Int(0), 0)
    extra: dict = spec(Map(), default_factory=dict)


@dataclass(kw_only=True)
class RobotEvent(Message):
    TYPE: ClassVar[str] = "robot_event"
    event: str = spec(Str(EVENTS), "mode")
    detail: str = spec(Str(max_len=1024), "")
    data: dict = spec(Map(), default_factory=dict)


OBJECT_FIELDS = {
    "id": Str(max_len=64),
    "cls": Str(max_len=64),
    "position": Vec(3, -1e3, 1e3),
    "size": Vec(3, 0.0, 100.0),
}


@dataclass(kw_only=True)
class Perception(Message):
    TYPE: ClassVar[str] = "perception"
    frame: str = spec(Str(max_len=64), "world")
    objects: tuple = spec(Struct(OBJECT_FIELDS), ())


@dataclass(kw_only=True)
class Estop(Message):
    """Engaged stops every robot and latches until a message with engaged=False."""

    TYPE: ClassVar[str] = "estop"
    engaged: bool = spec(Bool(), True)
    source: str = spec(Str(max_len=128), "")
    reason: str = spec(Str(max_len=512), "")


MESSAGE_TYPES: dict[str, type[Message]] = {
    cls.TYPE: cls
    for cls in (EmgBlock, ImuSample, GestureDecision, Feedback, InterpreterState,
                RobotCommand, RobotState, RobotEvent, Perception, Estop)
}


def encode(msg: Message) -> bytes:
    return msgpack.packb(msg.to_wire(), use_bin_type=True)


def decode_map(data: bytes | bytearray | memoryview) -> dict[str, Any]:
    """Bytes -> the raw wire map, checked for envelope only (type, v)."""
    if len(data) > MAX_PAYLOAD:
        raise ProtocolError(f"payload: {len(data)} bytes is more than {MAX_PAYLOAD}")
    try:
        m = msgpack.unpackb(bytes(data), raw=False, strict_map_key=True, max_bin_len=MAX_PAYLOAD)
    except Exception as e:  # msgpack raises several unrelated types
        raise ProtocolError(f"payload: not msgpack ({type(e).__name__}: {e})") from None
    if not isinstance(m, dict):
        raise ProtocolError(f"payload: expected a map, got {type(m).__name__}")
    v = m.get("v")
    if v != SCHEMA_VERSION:
        raise ProtocolError(f"v: schema version {v!r}, this build speaks {SCHEMA_VERSION}")
    if m.get("type") not in MESSAGE_TYPES:
        raise ProtocolError(f"type: {m.get('type')!r} is not a known message type")
    return m


def decode(data: bytes | bytearray | memoryview, expected: type[Message] | str | None = None) -> Message:
    m = decode_map(data)
    cls = MESSAGE_TYPES[m["type"]]
    if expected is not None:
        want = expected if isinstance(expected, str) else expected.TYPE
        if cls.TYPE != want:
            raise ProtocolError(f"type: got {cls.TYPE!r}, expected {want!r}")
    return cls.from_wire(m)
