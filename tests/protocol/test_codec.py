import math

import msgpack
import msgspec
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol.messages import (
    MESSAGE_TYPES,
    EmgBlock,
    Estop,
    Feedback,
    GestureDecision,
    ImuSample,
    InterpreterState,
    Perception,
    RobotCommand,
    RobotEvent,
    RobotState,
    decode,
    encode,
)
from protocol.schema import ProtocolError

EXAMPLES = [
    EmgBlock(seq=3, t_ns=10, fs=1000.0, samples=np.arange(32, dtype=np.float32).reshape(2, 16), label=4),
    EmgBlock(seq=4, t_ns=11, fs=200.0, samples=np.array([[1, -2, 3, 4, 5, 6, 7, -128]], dtype=np.int8)),
    ImuSample(seq=1, t_ns=2, forearm=(10.0, -60.0, 170.0), upper_arm=(0.0, 5.0, -3.0)),
    GestureDecision(seq=9, t_ns=99, class_name="point", class_index=6, confidence=0.93, rho=2.5,
                    rho_norm=0.4, pitch_bin=2, window_ms=200.0, model_id="m-1", label=6),
    Feedback(seq=1, t_ns=1, cue="vibration", intensity=0.7, duration_s=0.5, text="mode switch"),
    InterpreterState(seq=1, t_ns=1, sleeve="s1", command_set="rover1", selected_robot="rover1",
                     fsm_state="Idle", last_command={"ctype": "VJ", "name": "drive", "linear": 0.3}),
    RobotCommand(seq=5, t_ns=7, ctype="VJ", name="drive", args={"linear": 0.4, "angular": -0.2},
                 ttl_ms=300, source="i1", decision_t_ns=6),
    RobotCommand(seq=6, t_ns=8, ctype="MM", name="fingers", args={"closure": (1.0, 0.0, 0.0, 0.5)}),
    RobotCommand(seq=7, t_ns=9, ctype="PG", name="pick", args={"object_id": "obj2"}),
    RobotCommand(seq=8, t_ns=9, ctype="SP", name="u_turn"),
    RobotState(seq=1, t_ns=1, kind="arm", mode="mm", pose=(0.1, 0.2, 0.3, 0.0, 0.0, 1.0),
               joints=(0.1,) * 7, guard="ok", last_cmd_seq=5),
    RobotEvent(seq=1, t_ns=1, event="goal_reached", detail="within 0.2 m", data={"error_m": 0.2}),
    Perception(seq=1, t_ns=1, objects=({"id": "obj1", "cls": "box", "position": (0.5, 0.0, 0.7),
                                        "size": (0.05, 0.05, 0.1)},)),
    Estop(seq=1, t_ns=1, engaged=True, source="cli", reason="test"),
]


def test_every_message_type_has_an_example():
    assert {type(m).TYPE for m in EXAMPLES} == set(MESSAGE_TYPES)


@pytest.mark.parametrize("msg", EXAMPLES, ids=lambda m: m.TYPE)
def test_round_trip(msg):
    back = decode(encode(msg))
    assert type(back) is type(msg)
    for name, value in msgspec.structs.asdict(msg).items():
        got = getattr(back, name)
        if isinstance(value, np.ndarray):
            assert got.dtype == value.dtype and got.shape == value.shape
            assert np.array_equal(got, value)
        else:
            assert _norm(got) == _norm(value), name


def _norm(v):
    if isinstance(v, (list, tuple)):
        return [_norm(x) for x in v]
    if isinstance(v, dict):
        return {k: _norm(x) for k, x in v.items()}
    return v


def test_emg_travels_as_typed_binary_not_a_list():
    wire = msgpack.unpackb(encode(EXAMPLES[0]), raw=False)
    assert wire["samples"]["dtype"] == "<f4"
    assert wire["samples"]["shape"] == [2, 16]
    assert isinstance(wire["samples"]["data"], bytes)
    assert wire["v"] == 1 and wire["seq"] == 3 and wire["t_ns"] == 10


def _wire(msg, **changes):
    m = msgpack.unpackb(encode(msg), raw=False)
    m.update(changes)
    return msgpack.packb(m, use_bin_type=True)


@pytest.mark.parametrize("msg,field,value,needle", [
    (EXAMPLES[3], "confidence", 1.5, "gesture.confidence"),
    (EXAMPLES[3], "confidence", "high", "gesture.confidence"),
    (EXAMPLES[2], "forearm", [0.0, 95.0, 0.0], "imu.forearm[1]"),
    (EXAMPLES[2], "forearm", [0.0, math.nan, 0.0], "imu.forearm[1]"),
    (EXAMPLES[6], "ctype", "vj drive", "robot_cmd.ctype"),
    (EXAMPLES[6], "name", "a/b", "robot_cmd.name"),
    (EXAMPLES[6], "args", {"linear": math.inf}, "robot_cmd.args.linear"),
    (EXAMPLES[10], "kind", "rover*", "robot_state.kind"),
    (EXAMPLES[6], "seq", -1, "robot_cmd.seq"),
    (EXAMPLES[12], "objects", [{"id": "a"}], "perception.objects[0]"),
    (EXAMPLES[13], "engaged", 1, "estop.engaged"),
])
def test_bad_fields_are_named(msg, field, value, needle):
    with pytest.raises(ProtocolError) as e:
        decode(_wire(msg, **{field: value}))
    assert needle in str(e.value)


def test_array_with_wrong_byte_count_is_rejected():
    m = msgpack.unpackb(encode(EXAMPLES[0]), raw=False)
    m["samples"]["data"] = m["samples"]["data"][:-1]
    with pytest.raises(ProtocolError, match="emg.samples.data"):
        decode(msgpack.packb(m, use_bin_type=True))


def test_nan_in_emg_is_rejected():
    bad = EmgBlock(samples=np.array([[np.nan, 1.0]], np.float32))
    with pytest.raises(ProtocolError, match="NaN"):
        decode(encode(bad))


def test_wrong_schema_version_and_type():
    with pytest.raises(ProtocolError, match="schema version"):
        decode(_wire(EXAMPLES[4], v=2))
    with pytest.raises(ProtocolError, match="type"):
        decode(_wire(EXAMPLES[4], type="nope"))
    with pytest.raises(ProtocolError, match="expected 'gesture'"):
        decode(encode(EXAMPLES[4]), GestureDecision)
    no_type = msgpack.unpackb(encode(EXAMPLES[4]), raw=False)
    del no_type["type"]
    for expected in (None, Feedback):
        with pytest.raises(ProtocolError, match="type: None is not a known message type"):
            decode(msgpack.packb(no_type), expected)


def test_a_command_type_and_robot_kind_unknown_to_the_contract_round_trip():
    """Kinds and command types are open sets: the codec checks their form, not a list."""
    cmd = RobotCommand(ctype="TRAJ", name="follow", args={"waypoints": [[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]]})
    back = decode(encode(cmd))
    assert (back.ctype, back.name) == ("TRAJ", "follow")
    assert back.args["waypoints"] == [[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]]
    assert decode(encode(RobotState(kind="drone"))).kind == "drone"


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=512))
def test_random_bytes_never_crash(data):
    try:
        decode(data)
    except ProtocolError:
        pass


wire_values = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**63), 2**64 - 1) | st.floats() | st.text(max_size=8) | st.binary(max_size=8),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=4),
    max_leaves=12,
)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(EXAMPLES), st.data())
def test_wrong_typed_fields_are_rejected_or_valid(msg, data):
    wire = msgpack.unpackb(encode(msg), raw=False)
    field = data.draw(st.sampled_from(sorted(k for k in wire if k not in ("type", "v"))))
    wire[field] = data.draw(wire_values)
    try:
        back = decode(msgpack.packb(wire, use_bin_type=True))
    except ProtocolError as e:
        assert str(e)
    else:  # accepted: it must still be a well-formed message of the same type
        assert type(back) is type(msg)
        encode(back)


def test_a_field_missing_from_the_map_takes_its_default():
    wire = msgpack.unpackb(encode(EXAMPLES[3]), raw=False)
    del wire["label"], wire["rho_min"]
    back = decode(msgpack.packb(wire, use_bin_type=True), GestureDecision)
    assert (back.label, back.rho_min, back.confidence) == (-1, 0.0, 0.93)


def test_a_plain_msgpack_reader_sees_named_fields_in_envelope_order():
    wire = msgpack.unpackb(encode(EXAMPLES[6]), raw=False)
    assert list(wire)[:4] == ["type", "v", "seq", "t_ns"]
    assert wire["args"] == {"linear": 0.4, "angular": -0.2} and wire["ctype"] == "VJ"
