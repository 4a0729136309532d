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

Errors name the file and the field: ``WorldError("field.yaml: boxes[2].size: ...")``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pybullet as p
import pybullet_data
import yaml
from pybullet_utils.bullet_client import BulletClient

WORLDS_DIR = Path(__file__).parent / "worlds"
_COMMON = {"kind", "name", "gravity", "ground", "boxes", "platforms", "tables", "table",
           "gaps", "objects", "start"}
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


class _Reader:
    """Field checks that raise WorldError naming file and field."""

    def __init__(self, fname: str):
        self.f = fname

    def fail(self, where: str, what: str) -> None:
        raise WorldError(f"{self.f}: {where}: {what}")

    def num(self, where: str, v: Any, lo: float = -math.inf, hi: float = math.inf) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.fail(where, f"expected a number, got {v!r}")
        if not lo <= v <= hi:
            self.fail(where, f"{v} is outside [{lo}, {hi}]")
        return float(v)

    def vec(self, where: str, v: Any, n: int, lo: float = -1e4, hi: float = 1e4) -> tuple:
        if not isinstance(v, (list, tuple)) or len(v) != n:
            self.fail(where, f"expected a list of {n} numbers, got {v!r}")
        return tuple(self.num(f"{where}[{i}]", x, lo, hi) for i, x in enumerate(v))

    def text(self, where: str, v: Any) -> str:
        if not isinstance(v, str) or not v:
            self.fail(where, f"expected a non-empty string, got {v!r}")
        return v

    def mapping(self, where: str, v: Any) -> dict:
        if not isinstance(v, dict):
            self.fail(where, f"expected a mapping, got {type(v).__name__}")
        return v

    def items(self, where: str, v: Any) -> list:
        if v is None:
            return []
        if not isinstance(v, list):
            self.fail(where, f"expected a list, got {type(v).__name__}")
        return v

    def only(self, where: str, m: dict, allowed: set[str]) -> None:
        extra = set(m) - allowed
        if extra:
            self.fail(where, f"unknown field(s) {sorted(extra)}; allowed: {sorted(allowed)}")

    def color(self, where: str, m: dict, default: tuple) -> tuple:
        v = m.get("color", m.get("colour"))
        return default if v is None else self.vec(f"{where}.color", v, 4, 0.0, 1.0)


_BOX_FIELDS = {"id", "center", "size", "yaw_deg", "color", "colour", "friction"}
_OBJ_FIELDS = {"id", "cls", "shape", "size", "position", "mass", "yaw_deg", "color", "colour", "friction"}


def _box(r: _Reader, where: str, m: Any, role: str, default_id: str) -> Box:
    m = r.mapping(where, m)
    r.only(where, m, _BOX_FIELDS)
    if "center" not in m or "size" not in m:
        r.fail(where, "needs center and size")
    return Box(id=r.text(f"{where}.id", m.get("id", default_id)), role=role,
               center=r.vec(f"{where}.center", m["center"], 3),
               size=r.vec(f"{where}.size", m["size"], 3, 1e-4, 1e4),
               yaw_deg=r.num(f"{where}.yaw_deg", m.get("yaw_deg", 0.0), -360, 360),
               color=r.color(where, m, (0.55, 0.55, 0.6, 1.0) if role != "platform" else (0.7, 0.6, 0.4, 1.0)),
               friction=r.num(f"{where}.friction", m.get("friction", 1.0), 0.0, 10.0))


def _object(r: _Reader, where: str, m: Any) -> ObjectSpec:
    m = r.mapping(where, m)
    r.only(where, m, _OBJ_FIELDS)
    for need in ("id", "size", "position"):
        if need not in m:
            r.fail(where, f"{need}: missing")
    shape = m.get("shape", "box")
    if shape not in SHAPES:
        r.fail(f"{where}.shape", f"{shape!r} is not one of {SHAPES}")
    oid = r.text(f"{where}.id", m["id"])
    return ObjectSpec(id=oid, cls=r.text(f"{where}.cls", m.get("cls", oid)), shape=shape,
                      size=r.vec(f"{where}.size", m["size"], 3, 1e-4, 100.0),
                      position=r.vec(f"{where}.position", m["position"], 3),
                      mass=r.num(f"{where}.mass", m.get("mass", 0.1), 1e-4, 1e4),
                      yaw_deg=r.num(f"{where}.yaw_deg", m.get("yaw_deg", 0.0), -360, 360),
                      color=r.color(where, m, (0.8, 0.8, 0.8, 1.0)),
                      friction=r.num(f"{where}.friction", m.get("friction", 1.0), 0.0, 10.0))


def load_spec(path: str | Path) -> WorldSpec:
    """Read and check a world file (no physics)."""
    fpath = resolve(path)
    r = _Reader(fpath.name)
    try:
        data = yaml.safe_load(fpath.read_text())
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = f"line {mark.line + 1}" if mark else "yaml"
        raise WorldError(f"{fpath.name}: {line}: {getattr(e, 'problem', e)}") from None
    data = r.mapping("top level", data if data is not None else {})
    spec = WorldSpec(path=str(fpath), kind=str(data.get("kind", "")))
    spec.gravity = r.num("gravity", data.get("gravity", -9.81), -100, 100)
    ground = data.get("ground", {"friction": 1.0})
    if ground is not False:
        ground = r.mapping("ground", ground)
        r.only("ground", ground, {"friction"})
        spec.ground = {"friction": r.num("ground.friction", ground.get("friction", 1.0), 0, 10)}
    else:
        spec.ground = None
    tables = data.get("tables", [data["table"]] if "table" in data else [])
    for section, role in (("boxes", "box"), ("platforms", "platform")):
        for i, m in enumerate(r.items(section, data.get(section))):
            spec.statics.append(_box(r, f"{section}[{i}]", m, role, f"{role}{i}"))
    for i, m in enumerate(r.items("tables", tables)):
        spec.statics.append(_box(r, f"tables[{i}]", m, "table", "table" if i == 0 else f"table{i}"))
    for i, m in enumerate(r.items("gaps", data.get("gaps"))):
        spec.gaps.append(_box(r, f"gaps[{i}]", m, "gap", f"gap{i}"))
    for i, m in enumerate(r.items("objects", data.get("objects"))):
        spec.objects.append(_object(r, f"objects[{i}]", m))
    ids = [b.id for b in (*spec.statics, *spec.gaps, *spec.objects)]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        r.fail("ids", f"used more than once: {dup}")
    for rid, m in r.mapping("start", data.get("start", {})).items():
        m = r.mapping(f"start.{rid}", m)
        r.only(f"start.{rid}", m, {"position", "yaw_deg"})
        spec.starts[str(rid)] = Pose2(r.vec(f"start.{rid}.position", m.get("position", [0, 0, 0]), 3),
                                      r.num(f"start.{rid}.yaw_deg", m.get("yaw_deg", 0.0), -360, 360))
    spec.sections = {k: v for k, v in data.items() if k not in _COMMON}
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
