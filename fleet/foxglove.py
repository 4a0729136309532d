"""sleevelink traffic as Foxglove sees it: json channels, JSON Schemas, Foxglove's well-known schemas.

Foxglove shows msgpack as raw bytes (its message encodings are json, protobuf,
flatbuffer, ros1, cdr and omgidl), so every message is re-encoded as JSON with
a JSON Schema (schema encoding ``jsonschema``), and what Foxglove's panels
understand gets a second channel with Foxglove's own schema (field names and
enums as in Foxglove's message reference and the SDK's definitions):

| from | topic | schema |
| --- | --- | --- |
| every key | the key itself | ``sleevelink.<type>``, generated from protocol.messages |
| ``robot/<id>/state`` | ``<ns>/robot/<id>/tf`` | ``foxglove.FrameTransform`` world -> ``<id>`` |
| ``robot/<id>/state`` | ``<ns>/robot/<id>/pose`` | ``foxglove.PoseInFrame`` in ``world`` |
| ``robot/<id>/perception`` | ``<ns>/robot/<id>/scene`` | ``foxglove.SceneUpdate``: a cube per object |
| ``sleeve/<id>/imu`` | ``<ns>/sleeve/<id>/pointing`` | ``foxglove.SceneUpdate``: the pointing ray (an arrow) |
| ``robot/<id>/event``, ``estop`` | ``<ns>/robot/<id>/log``, ``<ns>/estop/log`` | ``foxglove.Log`` |

``Converter.convert(topic, payload)`` gives ``[(topic, schema_name, schema, message), ...]``
for one recorded or live sample; the MCAP export (``sleevelink record export
--format foxglove``) and the live server (``sleevelink foxglove``) both use it.
"""

from __future__ import annotations

import math
from typing import Any

import msgspec
import numpy as np

from protocol.keys import Keys
from protocol.messages import MESSAGE_TYPES, Message, decode
from protocol.schema import ProtocolError

from .viz import RAY_M, SHOULDER, WARN_EVENTS, rpy_quaternion

WORLD = "world"

# -- Foxglove's well-known schemas (JSON Schema form) ------------------------
_TIME = {"type": "object", "title": "time", "properties": {"sec": {"type": "integer", "minimum": 0},
                                                           "nsec": {"type": "integer", "minimum": 0,
                                                                    "maximum": 999999999}},
         "required": ["sec", "nsec"]}
_DURATION = {"type": "object", "title": "duration", "properties": {"sec": {"type": "integer"},
                                                                   "nsec": {"type": "integer", "minimum": 0,
                                                                            "maximum": 999999999}},
             "required": ["sec", "nsec"]}


def _obj(title: str, props: dict[str, Any]) -> dict[str, Any]:
    return {"type": "object", "title": title, "properties": props, "required": list(props)}


_NUM = {"type": "number"}
_VEC3 = _obj("foxglove.Vector3", {"x": _NUM, "y": _NUM, "z": _NUM})
_POINT3 = _obj("foxglove.Point3", {"x": _NUM, "y": _NUM, "z": _NUM})
_QUAT = _obj("foxglove.Quaternion", {"x": _NUM, "y": _NUM, "z": _NUM, "w": _NUM})
_POSE = _obj("foxglove.Pose", {"position": _VEC3, "orientation": _QUAT})
_COLOR = _obj("foxglove.Color", {"r": _NUM, "g": _NUM, "b": _NUM, "a": _NUM})
_CUBE = _obj("foxglove.CubePrimitive", {"pose": _POSE, "size": _VEC3, "color": _COLOR})
_ARROW = _obj("foxglove.ArrowPrimitive", {"pose": _POSE, "shaft_length": _NUM, "shaft_diameter": _NUM,
                                          "head_length": _NUM, "head_diameter": _NUM, "color": _COLOR})
_TEXT = _obj("foxglove.TextPrimitive", {"pose": _POSE, "billboard": {"type": "boolean"}, "font_size": _NUM,
                                        "scale_invariant": {"type": "boolean"}, "color": _COLOR,
                                        "text": {"type": "string"}})
_ENTITY = _obj("foxglove.SceneEntity", {
    "timestamp": _TIME, "frame_id": {"type": "string"}, "id": {"type": "string"}, "lifetime": _DURATION,
    "frame_locked": {"type": "boolean"},
    "metadata": {"type": "array", "items": _obj("foxglove.KeyValuePair", {"key": {"type": "string"},
                                                                         "value": {"type": "string"}})},
    "arrows": {"type": "array", "items": _ARROW}, "cubes": {"type": "array", "items": _CUBE},
    "spheres": {"type": "array"}, "cylinders": {"type": "array"}, "lines": {"type": "array"},
    "triangles": {"type": "array"}, "texts": {"type": "array", "items": _TEXT}, "models": {"type": "array"},
})
LOG_LEVELS = {"UNKNOWN": 0, "DEBUG": 1, "INFO": 2, "WARNING": 3, "ERROR": 4, "FATAL": 5}

FOXGLOVE_SCHEMAS: dict[str, dict[str, Any]] = {
    "foxglove.FrameTransform": _obj("foxglove.FrameTransform", {
        "timestamp": _TIME, "parent_frame_id": {"type": "string"}, "child_frame_id": {"type": "string"},
        "translation": _VEC3, "rotation": _QUAT}),
    "foxglove.PoseInFrame": _obj("foxglove.PoseInFrame", {
        "timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE}),
    "foxglove.SceneUpdate": _obj("foxglove.SceneUpdate", {
        "deletions": {"type": "array", "items": _obj("foxglove.SceneEntityDeletion", {
            "timestamp": _TIME, "type": {"type": "integer", "enum": [0, 1]}, "id": {"type": "string"}})},
        "entities": {"type": "array", "items": _ENTITY}}),
    "foxglove.Log": _obj("foxglove.Log", {
        "timestamp": _TIME, "level": {"type": "integer", "enum": sorted(LOG_LEVELS.values())},
        "message": {"type": "string"}, "name": {"type": "string"}, "file": {"type": "string"},
        "line": {"type": "integer", "minimum": 0}}),
}
for _s in FOXGLOVE_SCHEMAS.values():
    _s["$schema"] = "https://json-schema.org/draft/2020-12/schema"


# -- sleevelink's own messages as JSON Schemas -----------------------------------
def _array_schema(t: Any) -> dict[str, Any]:
    if t is np.ndarray:  # EMG blocks: rows of channel values
        return {"type": "array", "items": {"type": "array", "items": {"type": "number"}}}
    raise NotImplementedError(t)


def message_schema(cls: type[Message]) -> dict[str, Any]:
    """msgspec's JSON Schema of the message type, its own definition at the top (Foxglove reads
    the top level's properties), nested types under $defs."""
    (ref,), defs = msgspec.json.schema_components([cls], schema_hook=_array_schema)
    top = dict(defs[ref["$ref"].rsplit("/", 1)[1]])
    top.update({"$schema": "https://json-schema.org/draft/2020-12/schema", "title": f"sleevelink.{cls.TYPE}",
                "$defs": defs})
    return top


MESSAGE_SCHEMAS: dict[str, dict[str, Any]] = {f"sleevelink.{t}": message_schema(c) for t, c in MESSAGE_TYPES.items()}
RAW_SCHEMA_NAME = "sleevelink.raw"  # a payload that is not a protocol message: kept as text / base64
RAW_SCHEMA = {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": RAW_SCHEMA_NAME,
              "type": "object", "properties": {"text": {"type": "string"}, "base64": {"type": "string"}}}


def _builtin(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise NotImplementedError(type(o))


def message_json(msg: Message) -> dict[str, Any]:
    return msgspec.to_builtins(msg, enc_hook=_builtin)


# -- geometry ------------------------------------------------------------------
def quaternion(roll: float, pitch: float, yaw: float) -> dict[str, float]:
    x, y, z, w = rpy_quaternion(roll, pitch, yaw)
    return {"x": x, "y": y, "z": z, "w": w}


def stamp(ns: int) -> dict[str, int]:
    ns = max(0, int(ns))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _xyz(v) -> dict[str, float]:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def _entity(t_ns: int, eid: str, **prims) -> dict[str, Any]:
    e = {"timestamp": stamp(t_ns), "frame_id": WORLD, "id": eid, "lifetime": {"sec": 0, "nsec": 0},
         "frame_locked": False, "metadata": []}
    for k in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"):
        e[k] = prims.get(k, [])
    return e


_CLS_COLOR = {"rover": (0.3, 0.3, 0.9, 0.8), "obstacle": (0.8, 0.2, 0.2, 0.6)}


class Converter:
    """One sample in, Foxglove channels' messages out (stateless but for the key namespace)."""

    def __init__(self, keys: Keys):
        self.keys = keys
        self.skipped = 0

    def convert(self, topic: str, payload: bytes, log_ns: int) -> list[tuple[str, str, dict, dict]]:
        ns = self.keys.namespace
        try:
            msg = decode(payload)
        except ProtocolError:
            self.skipped += 1
            try:
                raw = {"text": payload.decode("utf-8")}
            except UnicodeDecodeError:
                import base64
                raw = {"base64": base64.b64encode(payload).decode()}
            return [(topic, RAW_SCHEMA_NAME, RAW_SCHEMA, raw)]
        name = f"sleevelink.{msg.TYPE}"
        out = [(topic, name, MESSAGE_SCHEMAS[name], message_json(msg))]
        parts = topic[len(ns) + 1:].split("/")
        owner = parts[1] if len(parts) == 3 else ""
        t = msg.t_ns or log_ns
        extra = getattr(self, f"_{msg.TYPE}", None)
        if extra is not None:
            for sub, schema_name, m in extra(owner, msg, t):
                out.append((f"{ns}/{sub}", schema_name, FOXGLOVE_SCHEMAS[schema_name], m))
        return out

    def _robot_state(self, rid: str, m, t: int):
        x, y, z, roll, pitch, yaw = m.pose
        q = quaternion(roll, pitch, yaw)
        yield (f"robot/{rid}/tf", "foxglove.FrameTransform",
               {"timestamp": stamp(t), "parent_frame_id": WORLD, "child_frame_id": rid,
                "translation": _xyz((x, y, z)), "rotation": q})
        yield (f"robot/{rid}/pose", "foxglove.PoseInFrame",
               {"timestamp": stamp(t), "frame_id": WORLD, "pose": {"position": _xyz((x, y, z)), "orientation": q}})

    def _perception(self, rid: str, m, t: int):
        ident = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
        entities = []
        for o in m.objects:
            r, g, b, a = _CLS_COLOR.get(o["cls"], (0.2, 0.7, 0.3, 0.7))
            pose = {"position": _xyz(o["position"]), "orientation": ident}
            label = {"pose": {"position": _xyz((o["position"][0], o["position"][1],
                                                o["position"][2] + o["size"][2] / 2 + 0.1)),
                              "orientation": ident},
                     "billboard": True, "font_size": 14.0, "scale_invariant": True,
                     "color": {"r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0}, "text": f"{o['id']} ({o['cls']})"}
            entities.append(_entity(t, f"{rid}/{o['id']}",
                                    cubes=[{"pose": pose, "size": _xyz(o["size"]),
                                            "color": {"r": r, "g": g, "b": b, "a": a}}], texts=[label]))
        # what the robot no longer sees goes: delete all of its entities, then add the current ones
        yield (f"robot/{rid}/scene", "foxglove.SceneUpdate",
               {"deletions": [{"timestamp": stamp(t), "type": 1, "id": ""}], "entities": entities})

    def _imu(self, sid: str, m, t: int):
        pitch, yaw = math.radians(m.forearm[1]), math.radians(m.forearm[2])
        arrow = {"pose": {"position": _xyz(SHOULDER), "orientation": quaternion(0.0, -pitch, yaw)},
                 "shaft_length": RAY_M * 0.9, "shaft_diameter": 0.02, "head_length": RAY_M * 0.1,
                 "head_diameter": 0.06, "color": {"r": 1.0, "g": 0.6, "b": 0.0, "a": 1.0}}
        yield (f"sleeve/{sid}/pointing", "foxglove.SceneUpdate",
               {"deletions": [], "entities": [_entity(t, f"{sid}/pointing", arrows=[arrow])]})

    def _robot_event(self, rid: str, m, t: int):
        level = LOG_LEVELS["WARNING"] if m.event in WARN_EVENTS else LOG_LEVELS["INFO"]
        yield (f"robot/{rid}/log", "foxglove.Log",
               {"timestamp": stamp(t), "level": level, "message": f"{m.event}: {m.detail}",
                "name": rid, "file": "", "line": 0})

    def _estop(self, _owner: str, m, t: int):
        yield ("estop/log", "foxglove.Log",
               {"timestamp": stamp(t), "level": LOG_LEVELS["ERROR"] if m.engaged else LOG_LEVELS["INFO"],
                "message": f"e-stop {'ENGAGED' if m.engaged else 'cleared'} by {m.source}: {m.reason}",
                "name": "estop", "file": "", "line": 0})
