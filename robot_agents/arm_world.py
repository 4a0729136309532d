"""The arm's world file (YAML) -> a checked description -> bodies in a PyBullet client.

A world is data, not code: the robot, the table, the workspace box, the scan
camera and the objects on the table. Every problem names the file and field.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pybullet as p
import pybullet_data
import yaml

DEFAULT_WORLD = Path(__file__).parent / "worlds" / "table.yaml"
SHAPES = ("box", "cylinder")


class WorldError(ValueError):
    """A world file that cannot be used; the message names the file and field."""


@dataclass(frozen=True)
class ObjectSpec:
    id: str
    cls: str
    shape: str
    size: tuple[float, float, float]  # box: x, y, z extents; cylinder: diameter, diameter, height
    position: tuple[float, float, float]
    mass: float = 0.1
    color: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)


@dataclass(frozen=True)
class CameraSpec:
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float] = (1.0, 0.0, 0.0)
    fov_deg: float = 60.0
    width: int = 160
    height: int = 160
    depth_noise_m: float = 0.002
    seed: int = 0


@dataclass(frozen=True)
class ArmWorld:
    urdf: str
    base: tuple[float, float, float]
    home: tuple[float, ...]
    table_center: tuple[float, float, float]
    table_size: tuple[float, float, float]
    workspace_min: tuple[float, float, float]
    workspace_max: tuple[float, float, float]
    camera: CameraSpec
    objects: tuple[ObjectSpec, ...] = field(default_factory=tuple)

    @property
    def table_top(self) -> float:
        return self.table_center[2] + self.table_size[2] / 2


class _Reader:
    """Pulls checked fields out of a nested YAML map, naming `file: a.b.c` on error."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, where: str, what: str) -> WorldError:
        return WorldError(f"{self.path}: {where}: {what}")

    def map(self, m: Any, where: str) -> dict:
        if not isinstance(m, dict):
            raise self.fail(where, f"expected a map, got {type(m).__name__}")
        return m

    def get(self, m: dict, key: str, where: str, default: Any = ...) -> Any:
        if key not in m:
            if default is ...:
                raise self.fail(f"{where}.{key}".lstrip("."), "missing")
            return default
        return m[key]

    def num(self, v: Any, where: str, lo: float = -1e6, hi: float = 1e6) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.fail(where, f"expected a number, got {v!r}")
        if not lo <= v <= hi:
            raise self.fail(where, f"{v} out of range [{lo}, {hi}]")
        return float(v)

    def vec(self, v: Any, n: int, where: str, lo: float = -1e6, hi: float = 1e6) -> tuple[float, ...]:
        if not isinstance(v, (list, tuple)) or len(v) != n:
            raise self.fail(where, f"expected a list of {n} numbers, got {v!r}")
        return tuple(self.num(x, f"{where}[{i}]", lo, hi) for i, x in enumerate(v))

    def text(self, v: Any, where: str, choices: tuple[str, ...] = ()) -> str:
        if not isinstance(v, str) or not v:
            raise self.fail(where, f"expected a non-empty string, got {v!r}")
        if choices and v not in choices:
            raise self.fail(where, f"{v!r} is not one of {', '.join(choices)}")
        return v


def load_arm_world(path: str | Path | None = None) -> ArmWorld:
    path = Path(path) if path else DEFAULT_WORLD
    try:
        raw = yaml.safe_load(path.read_text())
    except OSError as e:
        raise WorldError(f"{path}: cannot read ({e.strerror})") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = f"line {mark.line + 1}: " if mark else ""
        raise WorldError(f"{path}: {line}not valid YAML ({getattr(e, 'problem', e)})") from None
    r = _Reader(path)
    top = r.map(raw, "top level")
    if top.get("kind", "arm") != "arm":
        raise r.fail("kind", f"{top.get('kind')!r} is not an arm world")
    robot = r.map(r.get(top, "robot", ""), "robot")
    table = r.map(r.get(top, "table", ""), "table")
    ws = r.map(r.get(top, "workspace", ""), "workspace")
    ws_min = r.vec(r.get(ws, "min", "workspace"), 3, "workspace.min")
    ws_max = r.vec(r.get(ws, "max", "workspace"), 3, "workspace.max")
    if any(a >= b for a, b in zip(ws_min, ws_max)):
        raise r.fail("workspace", "min must be below max on every axis")
    objs = r.get(top, "objects", "", [])
    if not isinstance(objs, list):
        raise r.fail("objects", "expected a list")
    objects = tuple(_object(r, o, f"objects[{i}]") for i, o in enumerate(objs))
    ids = [o.id for o in objects]
    if len(set(ids)) != len(ids):
        raise r.fail("objects", f"object ids must be unique, got {ids}")
    home = r.vec(r.get(robot, "home", "robot"), 7, "robot.home", -3.2, 3.2)
    return ArmWorld(
        urdf=r.text(r.get(robot, "urdf", "robot", "franka_panda/panda.urdf"), "robot.urdf"),
        base=r.vec(r.get(robot, "base", "robot", [0, 0, 0]), 3, "robot.base"),
        home=home,
        table_center=r.vec(r.get(table, "center", "table"), 3, "table.center"),
        table_size=r.vec(r.get(table, "size", "table"), 3, "table.size", 1e-3, 100),
        workspace_min=ws_min,
        workspace_max=ws_max,
        camera=_camera(r, r.map(r.get(top, "camera", ""), "camera")),
        objects=objects,
    )


def _object(r: _Reader, o: Any, where: str) -> ObjectSpec:
    o = r.map(o, where)
    return ObjectSpec(
        id=r.text(r.get(o, "id", where), f"{where}.id"),
        cls=r.text(r.get(o, "cls", where), f"{where}.cls"),
        shape=r.text(r.get(o, "shape", where, "box"), f"{where}.shape", SHAPES),
        size=r.vec(r.get(o, "size", where), 3, f"{where}.size", 0.005, 1.0),
        position=r.vec(r.get(o, "position", where), 3, f"{where}.position"),
        mass=r.num(r.get(o, "mass", where, 0.1), f"{where}.mass", 1e-3, 50),
        color=r.vec(r.get(o, "color", where, [0.7, 0.7, 0.7, 1]), 4, f"{where}.color", 0, 1),
    )


def _camera(r: _Reader, c: dict) -> CameraSpec:
    return CameraSpec(
        eye=r.vec(r.get(c, "eye", "camera"), 3, "camera.eye"),
        target=r.vec(r.get(c, "target", "camera"), 3, "camera.target"),
        up=r.vec(r.get(c, "up", "camera", [1, 0, 0]), 3, "camera.up"),
        fov_deg=r.num(r.get(c, "fov_deg", "camera", 60), "camera.fov_deg", 5, 170),
        width=int(r.num(r.get(c, "width", "camera", 160), "camera.width", 16, 1024)),
        height=int(r.num(r.get(c, "height", "camera", 160), "camera.height", 16, 1024)),
        depth_noise_m=r.num(r.get(c, "depth_noise_m", "camera", 0.002), "camera.depth_noise_m", 0, 0.1),
        seed=int(r.num(r.get(c, "seed", "camera", 0), "camera.seed", 0, 2**31)),
    )


def build(client: int, world: ArmWorld) -> tuple[int, int, dict[str, int]]:
    """Load plane-free world bodies: (robot, table, {object id: body})."""
    p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
    p.setGravity(0, 0, -9.81, physicsClientId=client)
    robot = p.loadURDF(world.urdf, world.base, useFixedBase=True,
                       flags=p.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT, physicsClientId=client)
    half = [s / 2 for s in world.table_size]
    table = p.createMultiBody(
        0, p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client),
        p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.6, 0.45, 0.3, 1],
                            physicsClientId=client),
        world.table_center, physicsClientId=client)
    objects = {o.id: _object_body(client, o) for o in world.objects}
    return robot, table, objects


def _object_body(client: int, o: ObjectSpec) -> int:
    if o.shape == "box":
        half = [s / 2 for s in o.size]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=o.color, physicsClientId=client)
    else:
        r, h = o.size[0] / 2, o.size[2]
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=r, height=h, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_CYLINDER, radius=r, length=h, rgbaColor=o.color,
                                  physicsClientId=client)
    body = p.createMultiBody(o.mass, col, vis, o.position, physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=1.0, spinningFriction=0.001, rollingFriction=0.0,
                     physicsClientId=client)
    return body
