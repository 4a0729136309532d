"""Foxglove: `record export --format foxglove` gives json channels with JSON Schemas and
Foxglove's well-known schemas; `sleevelink foxglove` serves live traffic over the
Foxglove WebSocket protocol."""

from __future__ import annotations

import asyncio
import json
import struct
import time

import jsonschema
from mcap.reader import make_reader

from fleet.foxglove import FOXGLOVE_SCHEMAS
from fleet.mcap_read import Recording
from protocol.messages import Estop, Perception, RobotEvent, RobotState, encode
from tests.conftest import ROOT, endpoint, free_port, wait_for
from tests.fleet.conftest import rerun_mcap, sleevelink
from tests.fleet.recordings import write_recording

GOLDEN = ROOT / "tests" / "data" / "golden_s1.mcap"


def field_day_like(tmp_path) -> str:
    """The golden sleeve recording plus what robots say in a field day: poses, objects, events, e-stop."""
    with Recording(str(GOLDEN)) as rec:
        ns = rec.metadata()["recorder"]["namespace"]
        samples = [(ch.topic, m.data, m.log_time) for ch, m in rec.messages()]
    t0, t1 = samples[0][2], samples[-1][2]
    extra = []
    for i, t in enumerate(range(t0, t1, 50_000_000)):
        for rid, kind in (("rover1", "rover"), ("arm1", "arm")):
            extra.append((f"{ns}/robot/{rid}/state", encode(RobotState(
                seq=i + 1, t_ns=t, kind=kind, pose=(0.01 * i, 0.5, 0.0, 0.0, 0.0, 0.02 * i))), t + 1000))
        if i % 10 == 0:
            extra.append((f"{ns}/robot/rover1/perception", encode(Perception(seq=i + 1, t_ns=t, objects=(
                {"id": "course_obstacle_1", "cls": "obstacle", "position": (2.8, -1.5, 0.25), "size": (0.4, 1, 0.5)},
            ))), t + 2000))
    extra.append((f"{ns}/robot/rover1/event", encode(RobotEvent(
        seq=1, t_ns=t0 + 10, event="guard_tripped", detail="obstacle front")), t0 + 20))
    extra.append((f"{ns}/estop", encode(Estop(seq=1, t_ns=t1 - 10, engaged=True, source="test")), t1 - 5))
    out = tmp_path / "in"
    out.mkdir()
    return write_recording(out, sorted(samples + extra, key=lambda s: s[2]), ns)


def test_export_is_json_with_jsonschema_and_foxglove_poses(tmp_path):
    src = field_day_like(tmp_path)
    out = tmp_path / "foxglove.mcap"
    r = sleevelink("record", "export", src, "--format", "foxglove", "-o", str(out))
    assert r.returncode == 0, r.stderr
    with open(out, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        validators = {sid: jsonschema.Draft202012Validator(json.loads(s.data))
                      for sid, s in summary.schemas.items()}
        for s in summary.schemas.values():
            jsonschema.Draft202012Validator.check_schema(json.loads(s.data))
        assert all(s.encoding == "jsonschema" for s in summary.schemas.values())
        assert all(c.message_encoding == "json" for c in summary.channels.values())
        by_topic = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        counts: dict[str, int] = {}
        for schema, channel, message in reader.iter_messages():
            validators[schema.id].validate(json.loads(message.data))
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    ns = "golden"
    for rid in ("rover1", "arm1"):
        assert by_topic[f"{ns}/robot/{rid}/tf"] == "foxglove.FrameTransform"
        assert by_topic[f"{ns}/robot/{rid}/pose"] == "foxglove.PoseInFrame"
        assert counts[f"{ns}/robot/{rid}/tf"] == counts[f"{ns}/robot/{rid}/state"] > 10
    assert by_topic[f"{ns}/robot/rover1/scene"] == "foxglove.SceneUpdate"
    assert by_topic[f"{ns}/sleeve/s1/pointing"] == "foxglove.SceneUpdate"
    assert by_topic[f"{ns}/robot/rover1/log"] == by_topic[f"{ns}/estop/log"] == "foxglove.Log"
    assert by_topic[f"{ns}/sleeve/s1/gesture"] == "sleevelink.gesture"
    check = rerun_mcap("check", str(out))
    assert check.returncode == 0, check.stdout + check.stderr


def test_foxglove_schemas_use_the_sdks_field_names():
    """Our JSON form of Foxglove's schemas names the same fields as the SDK's own definitions."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import foxglove.messages as fm

    def names(schema):
        for k, v in schema.get("properties", {}).items():
            yield k
            yield from names(v)
            yield from names(v.get("items", {}))

    for name, schema in FOXGLOVE_SCHEMAS.items():
        sdk = getattr(fm, name.split(".")[1]).get_schema()
        assert sdk.name == name
        data = bytes(sdk.data)
        missing = {n for n in names(schema) if n.encode() not in data and n not in ("sec", "nsec")}
        assert not missing, f"{name}: {missing} are not fields of the SDK's {name}"


async def _subscribe_and_receive(port: int, topic: str, publish) -> tuple[dict, dict]:
    import websockets

    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"],
                                  open_timeout=10) as ws:
        info = json.loads(await asyncio.wait_for(ws.recv(), 10))
        assert info["op"] == "serverInfo"
        channel = None
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            publish()
            try:
                frame = await asyncio.wait_for(ws.recv(), 0.5)
            except asyncio.TimeoutError:
                continue
            if isinstance(frame, str):
                m = json.loads(frame)
                if m["op"] == "advertise":
                    for c in m["channels"]:
                        if c["topic"] == topic:
                            channel = c
                            await ws.send(json.dumps({"op": "subscribe",
                                                      "subscriptions": [{"id": 7, "channelId": c["id"]}]}))
                continue
            if channel is not None and frame[0] == 0x01:  # messageData
                sub_id, _log_ns = struct.unpack_from("<IQ", frame, 1)
                assert sub_id == 7
                return channel, json.loads(frame[13:])
        raise AssertionError(f"no message on {topic}")


def test_live_server_serves_foxglove_websocket(procs, tmp_path):
    zport, wport = free_port(), free_port()
    procs("foxglove", "--port", str(wport), "--listen", endpoint(zport), "--log-level", "WARNING")
    from tests.robot_agents.zenoh_helpers import open_session
    s = open_session(zport)
    try:
        seq = [0]

        def publish():
            seq[0] += 1
            s.put("sleevelink/robot/rover1/state",
                  encode(RobotState(seq=seq[0], t_ns=time.time_ns(), pose=(1.0, 2.0, 0.0, 0.0, 0.0, 0.5))))

        wait_for(lambda: _port_open(wport), timeout=30, what="the Foxglove server")
        channel, msg = asyncio.run(_subscribe_and_receive(wport, "sleevelink/robot/rover1/tf", publish))
        assert channel["encoding"] == "json" and channel["schemaName"] == "foxglove.FrameTransform"
        assert channel["schemaEncoding"] == "jsonschema"
        jsonschema.validate(msg, json.loads(channel["schema"]))
        assert msg["child_frame_id"] == "rover1" and msg["translation"] == {"x": 1.0, "y": 2.0, "z": 0.0}
    finally:
        s.close()


def _port_open(port: int) -> bool:
    import socket
    with socket.socket() as sock:
        sock.settimeout(0.2)
        return sock.connect_ex(("127.0.0.1", port)) == 0


def test_export_of_a_missing_file_is_one_line(tmp_path):
    r = sleevelink("record", "export", str(tmp_path / "missing.mcap"), "-o", str(tmp_path / "o.mcap"))
    assert r.returncode == 2 and r.stderr.strip().endswith("no such file")
