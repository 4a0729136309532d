"""One message type for every stream of DESIGN.md's key table, and their msgpack codec.

Every message is a msgpack map ``{"type", "v", "seq", "t_ns", ...fields}`` with
field names as keys, so any msgpack library reads it: ``v`` is the schema
version, ``seq`` the publisher's sequence number and ``t_ns`` the source's
timestamp in nanoseconds. Each message is a msgspec Struct whose field types
(protocol.schema) carry their ranges; decoding checks every field's type, shape
and range in msgspec's C decoder and raises :class:`ProtocolError` naming the
field. A field missing on the wire takes its default. Numpy arrays travel as
typed binary ``{dtype, shape, data}``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar, Union

import msgspec
import numpy as np
from msgspec import Meta

from .capabilities import check_ctype
from .keys import check_id
from .schema import Float, FloatList, Int, Map, OneOf, ProtocolError, Str, Vec, dotted, explain

SCHEMA_VERSION = 1
MAX_PAYLOAD = 16 * 1024 * 1024
EVENTS = (
    "guard_tripped", "guard_cleared", "deadman", "estop", "estop_cleared",
    "procedure_started", "procedure_done", "procedure_failed",
    "goal_accepted", "goal_progress", "goal_reached", "goal_failed",
    "grasp_result", "placed", "cmd_rejected", "contact", "mode",
    "pending", "pending_expired", "confirmed", "cancelled",
    "lease_granted", "lease_refused", "lease_released", "lease_expired", "lease_taken_over",
)
# Degrees, as the papers state arm angles (seed 000 §III, §IV-C).
ROLL_YAW = (-180.0, 180.0)
PITCH = (-90.0, 90.0)
RPY = Vec(3, (ROLL_YAW[0], PITCH[0], ROLL_YAW[0]), (ROLL_YAW[1], PITCH[1], ROLL_YAW[1]))
ARRAY_DTYPES = {name: np.dtype(name) for name in ("<f4", "<f8", "|i1", "<i2", "<i4", "|u1", "<u2")}
MAX_ARRAY_ELEMS = 1 << 22


class Message(msgspec.Struct, kw_only=True, tag_field="type"):
    TYPE: ClassVar[str] = ""
    v: Int(SCHEMA_VERSION, SCHEMA_VERSION) = SCHEMA_VERSION
    seq: Int(0) = 0
    t_ns: Int(0) = 0

    def validate(self) -> None:
        """Cross-field checks; single fields are checked by their types."""

    def to_wire(self) -> dict[str, Any]:
        """The map any msgpack reader gets for this message."""
        return msgspec.msgpack.decode(encode(self))

    @classmethod
    def from_wire(cls, m: dict[str, Any]) -> Message:
        """A wire map checked as :func:`decode` checks bytes."""
        return decode(_ENCODER.encode(m), cls)


def _zeros() -> np.ndarray:
    return np.zeros((0, 1), np.float32)


class EmgBlock(Message, tag="emg", kw_only=True):
    """Raw EMG: ``samples`` is (n_samples, n_channels); t_ns is the first sample's time."""

    fs: Float(1.0, 100_000.0) = 1000.0
    samples: np.ndarray = msgspec.field(default_factory=_zeros)
    label: Int(-1, 1000) = -1  # ground truth when a dataset or script knows it

    def validate(self) -> None:
        if self.samples.ndim != 2:
            raise ProtocolError(f"emg.samples.shape: expected 2 dimensions, got {self.samples.ndim}")
        if self.samples.shape[1] < 1 or self.samples.shape[1] > 256:
            raise ProtocolError(f"emg.samples: {self.samples.shape[1]} channels, expected 1..256")


class ImuSample(Message, tag="imu", kw_only=True):
    """Forearm and upper-arm roll, pitch, yaw in degrees."""

    forearm: RPY = (0.0, 0.0, 0.0)
    upper_arm: RPY = (0.0, 0.0, 0.0)


class GestureDecision(Message, tag="gesture", kw_only=True):
    """One on-device decision per window; t_ns is the window's end."""

    class_name: Str(64) = "rest"
    class_index: Int(-1, 1000) = 0
    confidence: Float(0.0, 1.0) = 1.0
    rejected: bool = False
    rho: Float(0.0) = 0.0  # force, seed 000 eq. 1: rho = ||x||
    rho_norm: Float(0.0, 1.0) = 0.0
    # this class's calibrated force range (seed 000 eq. 1); 0, 0 when the sleeve has none
    rho_min: Float(0.0) = 0.0
    rho_max: Float(0.0) = 0.0
    pitch_bin: Int(-1, 64) = -1
    window_ms: Float(1.0, 10_000.0) = 200.0
    model_id: Str(128) = ""
    label: Int(-1, 1000) = -1  # ground truth, when the source knows it
    # why a rejected decision was rejected: "" (unsure), "stream_lost", "gap", "flat_channel:3", ...
    reason: Str(128) = ""


class Feedback(Message, tag="feedback", kw_only=True):
    """A haptic or visual cue to the operator."""

    cue: OneOf(("vibration", "visual", "text")) = "text"
    intensity: Float(0.0, 1.0) = 0.0
    duration_s: Float(0.0, 60.0) = 0.0
    text: Str(1024) = ""


class InterpreterState(Message, tag="interpreter_state", kw_only=True):
    sleeve: Str(128) = ""
    command_set: Str(128) = ""
    selected_robot: Str(128) = ""
    fsm_state: Str(64) = ""
    last_command: Map = msgspec.field(default_factory=dict)


class RobotCommand(Message, tag="robot_cmd", kw_only=True):
    """A typed command for one robot.

    ``ctype`` is the command type (the autonomy level: MM, VJ, SP, PG, FSM,
    STOP, or one a robot kind brings), ``name`` says which command of that type
    and ``args`` its arguments. Which (ctype, name) a robot accepts and the
    shape of their args is the robot kind's capability table
    (protocol/capabilities.py), checked by the robot and by the interpreter;
    the codec checks the generic shape only, so a new command needs no change
    here. ``ttl_ms`` bounds its life; ``decision_t_ns`` is the window end of the
    gesture that caused it, so a robot can report decision-to-actuation latency.
    """

    ctype: Str(16) = "STOP"
    name: Str(64) = "stop"
    args: Map = msgspec.field(default_factory=dict)
    ttl_ms: Int(1, 600_000) = 500
    source: Str(128) = ""
    decision_t_ns: Int(0) = 0

    def validate(self) -> None:
        for what, ok, v in (("ctype", check_ctype, self.ctype), ("name", check_id, self.name)):
            try:
                ok(v)
            except ValueError as e:
                raise ProtocolError(f"robot_cmd.{what}: {e}") from None


class RobotState(Message, tag="robot_state", kw_only=True):
    """Pose is (x, y, z, roll, pitch, yaw) in m and rad in the robot's world frame."""

    kind: Str(64) = "rover"  # an id (keys.check_id): robot kinds are an open set
    mode: Str(64) = "idle"
    pose: Vec(6, -1e4, 1e4) = (0.0,) * 6
    joints: FloatList(64) = ()
    velocity: Vec(2, -100.0, 100.0) = (0.0, 0.0)
    guard: Str(128) = "ok"
    estop: bool = False
    last_cmd_seq: Int(-1) = -1
    applied_decision_t_ns: Int(0) = 0
    applied_t_ns: Int(0) = 0
    extra: Map = msgspec.field(default_factory=dict)

    def validate(self) -> None:
        try:
            check_id(self.kind, "kind")
        except ValueError as e:
            raise ProtocolError(f"robot_state.kind: {e}") from None


class RobotEvent(Message, tag="robot_event", kw_only=True):
    event: OneOf(EVENTS) = "mode"
    detail: Str(1024) = ""
    data: Map = msgspec.field(default_factory=dict)


class PerceivedObject(msgspec.Struct):
    """One object a robot perceives; every field is required."""

    id: Str(64)
    cls: Str(64)
    position: Vec(3, -1e3, 1e3)
    size: Vec(3, 0.0, 100.0)


class Perception(Message, tag="perception", kw_only=True):
    """``objects`` decode as plain dicts {id, cls, position, size} (PerceivedObject checks them)."""

    frame: Str(64) = "world"
    objects: Annotated[tuple[PerceivedObject, ...], Meta(max_length=256)] = ()

    def validate(self) -> None:
        self.objects = tuple(msgspec.structs.asdict(o) if isinstance(o, PerceivedObject) else o
                             for o in self.objects)


class Estop(Message, tag="estop", kw_only=True):
    """Engaged stops every robot and latches until a message with engaged=False."""

    engaged: bool = True
    source: Str(128) = ""
    reason: Str(512) = ""


MESSAGE_TYPES: dict[str, type[Message]] = {}
for _cls in (EmgBlock, ImuSample, GestureDecision, Feedback, InterpreterState,
             RobotCommand, RobotState, RobotEvent, Perception, Estop):
    _cls.TYPE = _cls.__struct_config__.tag  # the wire's "type", declared once as the Struct's tag
    MESSAGE_TYPES[_cls.TYPE] = _cls
AnyMessage = Union[tuple(MESSAGE_TYPES.values())]  # type: ignore[valid-type]


# -- numpy arrays as {dtype, shape, data} ------------------------------------------
def encode_array(arr: np.ndarray) -> dict[str, Any]:
    arr = np.ascontiguousarray(arr)
    dtype = arr.dtype.newbyteorder("<") if arr.dtype.byteorder == ">" else arr.dtype
    arr = arr.astype(dtype, copy=False)
    return {"dtype": dtype.str, "shape": list(arr.shape), "data": arr.tobytes()}


def _enc_hook(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return encode_array(obj)
    if isinstance(obj, np.generic):
        return obj.item()
    raise NotImplementedError(f"cannot encode {type(obj).__name__}")


def _dec_hook(tp: type, v: Any) -> Any:
    """An array map back to an ndarray. Sub-field problems start with '.name: ' (see _error)."""
    if tp is not np.ndarray:
        raise NotImplementedError(f"cannot decode {tp}")
    if not isinstance(v, dict) or set(v) != {"dtype", "shape", "data"}:
        raise ValueError("expected an array map with dtype, shape and data")
    dtype, shape, data = v["dtype"], v["shape"], v["data"]
    if dtype not in ARRAY_DTYPES:
        raise ValueError(f".dtype: {dtype!r} is not one of {', '.join(ARRAY_DTYPES)}")
    if not isinstance(shape, list) or not all(
            isinstance(s, int) and not isinstance(s, bool) and 0 <= s <= MAX_ARRAY_ELEMS for s in shape):
        raise ValueError(".shape: expected a list of non-negative integers")
    if not isinstance(data, bytes):
        raise ValueError(f".data: expected bytes, got {type(data).__name__}")
    n = math.prod(shape)
    if n > MAX_ARRAY_ELEMS:
        raise ValueError(f".shape: {n} elements is more than {MAX_ARRAY_ELEMS}")
    dt = ARRAY_DTYPES[dtype]
    if len(data) != n * dt.itemsize:
        raise ValueError(f".data: {len(data)} bytes do not match shape {shape} of {dtype}")
    arr = np.frombuffer(data, dtype=dt).reshape(shape)
    if dt.kind == "f" and not np.isfinite(arr).all():
        raise ValueError("contains NaN or infinite values")
    return arr


_ENCODER = msgspec.msgpack.Encoder(enc_hook=_enc_hook)
# One decoder for the union of all types: it requires the "type" tag (a decoder of one
# Struct type would take a map without it), and decode() then checks it is the one expected.
_DECODER = msgspec.msgpack.Decoder(AnyMessage, dec_hook=_dec_hook)


def encode(msg: Message) -> bytes:
    return _ENCODER.encode(msg)


def decode_map(data: bytes | bytearray | memoryview) -> dict[str, Any]:
    """Bytes -> the raw wire map, checked for envelope only (type, v)."""
    if len(data) > MAX_PAYLOAD:
        raise ProtocolError(f"payload: {len(data)} bytes is more than {MAX_PAYLOAD}")
    try:
        m = msgspec.msgpack.decode(data)
    except msgspec.MsgspecError as e:
        raise ProtocolError(f"payload: not msgpack ({e})") from None
    if not isinstance(m, dict) or not all(isinstance(k, str) for k in m):
        raise ProtocolError(f"payload: expected a map with string keys, got {type(m).__name__}")
    v = m.get("v")
    if v != SCHEMA_VERSION or isinstance(v, bool):
        raise ProtocolError(f"v: schema version {v!r}, this build speaks {SCHEMA_VERSION}")
    if m.get("type") not in MESSAGE_TYPES:
        raise ProtocolError(f"type: {m.get('type')!r} is not a known message type")
    return m


def decode(data: bytes | bytearray | memoryview, expected: type[Message] | str | None = None) -> Message:
    want = expected if isinstance(expected, str) or expected is None else expected.TYPE
    if want is not None and want not in MESSAGE_TYPES:
        raise ValueError(f"decode: {want!r} is not a message type")
    if len(data) > MAX_PAYLOAD:
        raise ProtocolError(f"payload: {len(data)} bytes is more than {MAX_PAYLOAD}")
    try:
        msg = _DECODER.decode(data)
    except msgspec.MsgspecError as e:
        raise _error(data, want, e) from None
    if want is not None and msg.TYPE != want:
        raise ProtocolError(f"type: got {msg.TYPE!r}, expected {want!r}")
    msg.validate()
    return msg


def _error(data: Any, want: str | None, e: msgspec.MsgspecError) -> ProtocolError:
    """The one-line problem of a payload msgspec refused (the slow path: only for bad input)."""
    m = decode_map(data)  # raises for a payload that is not a protocol map at all
    if want is not None and m["type"] != want:
        return ProtocolError(f"type: got {m['type']!r}, expected {want!r}")
    cls = MESSAGE_TYPES[m["type"]]
    if not isinstance(e, msgspec.ValidationError):
        return ProtocolError(f"payload: {e}")
    path, problem = explain(e, m, cls)
    if problem.startswith("."):  # a sub-field of an array map, from _dec_hook
        sub, _, problem = problem[1:].partition(": ")
        path.append(sub)
    return ProtocolError(f"{dotted([cls.TYPE, *path])}: {problem}")
