"""World files (YAML) loaded into one PyBullet DIRECT client per robot process.

A world is a file in robot_agents/worlds/, not code. Sections every robot kind
shares (all positions in metres in the field frame: x forward from the
operator, z up; every field optional except where said):

    kind: rover                         # which robot kind the world is for (informative)
    gravity: -9.81
    ground: {friction: 1.0}             # an infinite plane at z = 0; `ground: false` for none
    boxes:                              # static obstacles / walls
      - {id: wall, center: [3, 0, 0.25], size: [0.2, 2, 0.5], yaw_deg: 0, color: [r, g, b, a], friction: 1}
    platforms:                          # static raised boxes; their sides are the edges (ledges)
      - {id: deck, center: [..], size: [..]}
    tables:                             # static boxes (`table:` with one is also accepted)
      - {id: table, center: [..], size: [..]}
    gaps:                               # named regions (no body): e.g. where the bridge goes
      - {id: bridge_gap, center: [..], size: [..]}
    objects:                            # dynamic bodies
      - {id: cube, cls: cube, shape: box|cylinder|sphere, size: [x, y, z], position: [..],
         mass: 0.1, color: [..], yaw_deg: 0, friction: 1}
    start:                              # robot start poses, by robot id, else `default`
      default: {position: [0, 0, 0], yaw_deg: 0}
      rover2: {position: [..], yaw_deg: 90}

Any other top-level section (e.g. the arm's `robot`, `workspace`, `camera`) is
kept in ``WorldSpec.sections`` for that robot's core to read and check.
``color`` and ``colour`` are both accepted. For a cylinder ``size`` is
[diameter, diameter, height]; for a sphere [d, d, d].

The fields are declared once, as the Structs WorldDoc, BoxDoc, ObjectDoc, ...; errors
name the file, line and field: ``WorldError("field.yaml:23: boxes[2].size[0]: ...")``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import msgspec
import pybullet as p
import pybullet_data
from pybullet_utils.bullet_client import BulletClient

from protocol.schema import Float, ListOf, Name, OneOf, Str, Vec, dotted
from protocol.yamlfile import Where, convert, read

T = TypeVar("T")

WORLDS_DIR = Path(__file__).parent / "worlds"
SHAPES = ("box", "cylinder", "sphere")


class WorldError(ValueError):
    """A world file that cannot be used; the message names the file and field."""


@dataclass
class Box:
    id: str
    role: str            # box, platform, table, gap
    center: tuple
    size: tuple
    yaw_deg: float = 0.0
    color: tuple = (0.6, 0.6, 0.6, 1.0)
    friction: float = 1.0


@dataclass
class ObjectSpec:
    id: str
    cls: str
    shape: str
    size: tuple
    position: tuple
    mass: float
    yaw_deg: float = 0.0
    color: tuple = (0.8, 0.8, 0.8, 1.0)
    friction: float = 1.0


@dataclass
class Pose2:
    position: tuple
    yaw_deg: float = 0.0


@dataclass
class WorldSpec:
    path: str
    kind: str = ""
    gravity: float = -9.81
    ground: dict | None = field(default_factory=lambda: {"friction": 1.0})
    statics: list[Box] = field(default_factory=list)
    gaps: list[Box] = field(default_factory=list)
    objects: list[ObjectSpec] = field(default_factory=list)
    starts: dict[str, Pose2] = field(default_factory=dict)
    sections: dict[str, Any] = field(default_factory=dict)
    where: Where | None = None

    def section(self, name: str, type_: type[T], default: Any = msgspec.UNSET) -> T:
        """A robot kind's own top-level section as its Struct, errors naming file, line and field."""
        if name not in self.sections and default is not msgspec.UNSET:
            return default
        where = self.where or Where(self.path, error=WorldError)
        if name not in self.sections:
            raise where.error([name], "missing")
        return convert(self.sections[name], type_, where.at(name))

    def start_for(self, rid: str) -> Pose2:
        return self.starts.get(rid) or self.starts.get("default") or Pose2((0.0, 0.0, 0.0))

    def by_id(self, bid: str) -> Box | ObjectSpec:
        for b in (*self.statics, *self.gaps, *self.objects):
            if b.id == bid:
                return b
        raise KeyError(f"{self.path}: no body or region with id {bid!r}")


def resolve(path: str | Path) -> Path:
    """A path as given, else a file of that name in robot_agents/worlds/."""
    cand = Path(path)
    if cand.exists():
        return cand
    for name in (cand.name, cand.name + ".yaml"):
        if (WORLDS_DIR / name).exists():
            return WORLDS_DIR / name
    known = ", ".join(sorted(f.name for f in WORLDS_DIR.glob("*.yaml")))
    raise WorldError(f"{path}: no such world file (built-in worlds: {known})")


Color = Vec(4, 0.0, 1.0)
Position = Vec(3, -1e4, 1e4)
YawDeg = Float(-360.0, 360.0)
Friction = Float(0.0, 10.0)


class BoxDoc(msgspec.Struct, forbid_unknown_fields=True):
    center: Position
    size: Vec(3, 1e-4, 1e4)
    id: Name() | None = None
    yaw_deg: YawDeg = 0.0
    color: Color | None = None
    colour: Color | None = None
    friction: Friction = 1.0


class ObjectDoc(msgspec.Struct, forbid_unknown_fields=True):
    id: Name()
    size: Vec(3, 1e-4, 100.0)
    position: Position
    cls: Name() | None = None
    shape: OneOf(SHAPES) = "box"
    mass: Float(1e-4, 1e4) = 0.1
    yaw_deg: YawDeg = 0.0
    color: Color | None = None
    colour: Color | None = None
    friction: Friction = 1.0


class StartDoc(msgspec.Struct, forbid_unknown_fields=True):
    position: Position = (0.0, 0.0, 0.0)
    yaw_deg: YawDeg = 0.0


class GroundDoc(msgspec.Struct, forbid_unknown_fields=True):
    friction: Friction = 1.0


Boxes = ListOf(BoxDoc, 4096) | None


class WorldDoc(msgspec.Struct):
    """The sections every robot kind shares; any other top-level section is kept for the robot's core."""

    kind: Str(64) = ""
    name: Str(256) = ""
    gravity: Float(-100.0, 100.0) = -9.81
    ground: GroundDoc | bool = True       # false: no ground plane
    boxes: Boxes = None
    platforms: Boxes = None
    tables: Boxes = None
    table: BoxDoc | None = None
    gaps: Boxes = None
    objects: ListOf(ObjectDoc, 4096) | None = None
    start: dict[Name(), StartDoc] | None = None


_SHARED = {f.encode_name for f in msgspec.structs.fields(WorldDoc)}
_ROLES = (("boxes", "box"), ("platforms", "platform"), ("tables", "table"), ("gaps", "gap"))


def _color(d: BoxDoc | ObjectDoc, default: tuple) -> tuple:
    return d.color or d.colour or default


def _box(d: BoxDoc, role: str, default_id: str) -> Box:
    color = (0.55, 0.55, 0.6, 1.0) if role != "platform" else (0.7, 0.6, 0.4, 1.0)
    return Box(id=d.id or default_id, role=role, center=d.center, size=d.size, yaw_deg=d.yaw_deg,
               color=_color(d, color), friction=d.friction)


def _object(d: ObjectDoc) -> ObjectSpec:
    return ObjectSpec(id=d.id, cls=d.cls or d.id, shape=d.shape, size=d.size, position=d.position, mass=d.mass,
                      yaw_deg=d.yaw_deg, color=_color(d, (0.8, 0.8, 0.8, 1.0)), friction=d.friction)


def load_spec(path: str | Path) -> WorldSpec:
    """Read and check a world file (no physics)."""
    fpath = resolve(path)
    raw, where = read(fpath, "world", WorldError)
    raw = {} if raw is None else raw
    d = convert(raw, WorldDoc, where)
    spec = WorldSpec(path=str(fpath), kind=d.kind, gravity=d.gravity, where=where)
    spec.ground = None if d.ground is False else {"friction": 1.0 if d.ground is True else d.ground.friction}
    placed: list[tuple[list, Box | ObjectSpec]] = []   # (where it was written, body)
    sections = {name: getattr(d, name) or [] for name, _ in _ROLES}
    if d.table is not None and not sections["tables"]:
        sections["tables"] = [d.table]
    for name, role in _ROLES:
        for i, b in enumerate(sections[name]):
            default_id = "table" if role == "table" and i == 0 else f"{role}{i}"
            box = _box(b, role, default_id)
            (spec.gaps if role == "gap" else spec.statics).append(box)
            placed.append(([name, i] if name in raw else ["table"], box))
    for i, o in enumerate(d.objects or []):
        spec.objects.append(_object(o))
        placed.append((["objects", i], spec.objects[-1]))
    first: dict[str, list] = {}
    for at, body in placed:
        if body.id in first:
            raise where.error([*at, "id"], f"{body.id!r} is used more than once (first at {dotted(first[body.id])})")
        first[body.id] = at
    spec.starts = {rid: Pose2(s.position, s.yaw_deg) for rid, s in (d.start or {}).items()}
    spec.sections = {k: v for k, v in raw.items() if k not in _SHARED}
    return spec


def _quat(yaw_deg: float) -> tuple:
    return p.getQuaternionFromEuler((0.0, 0.0, math.radians(yaw_deg)))


class World:
    """A world spec built in its own PyBullet DIRECT client (``self.p``: a BulletClient).

    ``body[id]`` is the PyBullet body of each box / object, ``names[body]`` the reverse.
    """

    def __init__(self, spec: WorldSpec):
        self.spec = spec
        self.p = BulletClient(connection_mode=p.DIRECT)
        self.p.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.p.setGravity(0, 0, spec.gravity)
        self.p.setTimeStep(1.0 / 240.0)
        self.body: dict[str, int] = {}
        if spec.ground is not None:
            self.body["ground"] = self.p.loadURDF("plane.urdf")
            self.p.changeDynamics(self.body["ground"], -1, lateralFriction=spec.ground["friction"])
        for b in spec.statics:
            self.body[b.id] = self._add_box(b.center, b.size, b.yaw_deg, b.color, 0.0, b.friction)
        for o in spec.objects:
            self.body[o.id] = self._add_object(o)
        self.names = {v: k for k, v in self.body.items()}

    @classmethod
    def load(cls, path: str | Path) -> World:
        return cls(load_spec(path))

    def _add_box(self, center, size, yaw_deg, color, mass, friction) -> int:
        half = [s / 2 for s in size]
        col = self.p.createCollisionShape(p.GEOM_BOX, halfExtents=half)
        vis = self.p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=color)
        bid = self.p.createMultiBody(mass, col, vis, basePosition=center, baseOrientation=_quat(yaw_deg))
        self.p.changeDynamics(bid, -1, lateralFriction=friction)
        return bid

    def _add_object(self, o: ObjectSpec) -> int:
        if o.shape == "box":
            return self._add_box(o.position, o.size, o.yaw_deg, o.color, o.mass, o.friction)
        if o.shape == "cylinder":
            kw = {"radius": o.size[0] / 2, "height": o.size[2]}
            col = self.p.createCollisionShape(p.GEOM_CYLINDER, **kw)
            vis = self.p.createVisualShape(p.GEOM_CYLINDER, length=o.size[2], radius=o.size[0] / 2,
                                           rgbaColor=o.color)
        else:
            col = self.p.createCollisionShape(p.GEOM_SPHERE, radius=o.size[0] / 2)
            vis = self.p.createVisualShape(p.GEOM_SPHERE, radius=o.size[0] / 2, rgbaColor=o.color)
        bid = self.p.createMultiBody(o.mass, col, vis, basePosition=o.position, baseOrientation=_quat(o.yaw_deg))
        self.p.changeDynamics(bid, -1, lateralFriction=o.friction)
        return bid

    def add_kinematic_box(self, name: str, size: tuple, color=(0.3, 0.3, 0.8, 1.0)) -> int:
        """A massless box moved only by reset calls (a mirrored peer robot)."""
        bid = self._add_box((0.0, 0.0, -10.0), size, 0.0, color, 0.0, 1.0)
        self.body[name] = bid
        self.names[bid] = name
        return bid

    def close(self) -> None:
        try:
            self.p.disconnect()
        except Exception:
            pass
