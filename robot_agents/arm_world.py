"""The arm's own sections of a world file (robot, workspace, camera), checked.

The shared loader (world.py) builds the table and the objects; this module
reads what only the arm needs from ``WorldSpec.sections`` and names the file
and field on every problem, e.g. ``table.yaml: workspace.min[2]: ...``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .world import World, WorldError, WorldSpec

DEFAULT_URDF = "franka_panda/panda.urdf"
GRIPPER, DEXTEROUS_HAND = "gripper", "dexterous_hand"
END_EFFECTORS = (GRIPPER, DEXTEROUS_HAND)  # seed 002 §3.1: the two end effectors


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
    """The arm's view of a loaded world: its built bodies plus the arm-only settings."""

    world: World
    urdf: str
    base: tuple[float, float, float]
    home: tuple[float, ...]
    table: str  # id of the table the objects stand on
    workspace_min: tuple[float, float, float]
    workspace_max: tuple[float, float, float]
    camera: CameraSpec
    end_effector: str = GRIPPER

    @property
    def table_box(self):
        return self.world.spec.by_id(self.table)

    @property
    def table_top(self) -> float:
        b = self.table_box
        return b.center[2] + b.size[2] / 2

    @property
    def objects(self):
        return self.world.spec.objects


class _Sections:
    def __init__(self, spec: WorldSpec):
        self.fname = Path(spec.path).name
        self.sections = spec.sections

    def fail(self, where: str, what: str) -> WorldError:
        return WorldError(f"{self.fname}: {where}: {what}")

    def section(self, name: str, required: bool = True) -> dict:
        m = self.sections.get(name)
        if m is None and not required:
            return {}
        if not isinstance(m, dict):
            raise self.fail(name, "missing" if m is None else f"expected a mapping, got {type(m).__name__}")
        return m

    def only(self, where: str, m: dict, allowed: set[str]) -> None:
        extra = set(m) - allowed
        if extra:
            raise self.fail(where, f"unknown field(s) {sorted(extra)}; allowed: {sorted(allowed)}")

    def num(self, where: str, v: Any, lo: float, hi: float) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.fail(where, f"expected a number, got {v!r}")
        if not lo <= v <= hi:
            raise self.fail(where, f"{v} is outside [{lo}, {hi}]")
        return float(v)

    def vec(self, where: str, v: Any, n: int, lo: float = -1e3, hi: float = 1e3) -> tuple:
        if not isinstance(v, (list, tuple)) or len(v) != n:
            raise self.fail(where, f"expected a list of {n} numbers, got {v!r}")
        return tuple(self.num(f"{where}[{i}]", x, lo, hi) for i, x in enumerate(v))

    def get(self, where: str, m: dict, key: str) -> Any:
        if key not in m:
            raise self.fail(f"{where}.{key}", "missing")
        return m[key]


def arm_world(world: World) -> ArmWorld:
    s = _Sections(world.spec)
    robot = s.section("robot")
    s.only("robot", robot, {"urdf", "base", "home", "end_effector"})
    ws = s.section("workspace")
    s.only("workspace", ws, {"min", "max"})
    lo = s.vec("workspace.min", s.get("workspace", ws, "min"), 3)
    hi = s.vec("workspace.max", s.get("workspace", ws, "max"), 3)
    if any(a >= b for a, b in zip(lo, hi)):
        raise s.fail("workspace", f"min {list(lo)} must be below max {list(hi)} on every axis")
    tables = [b.id for b in world.spec.statics if b.role == "table"]
    if not tables:
        raise s.fail("table", "an arm world needs a table")
    urdf = robot.get("urdf", DEFAULT_URDF)
    if not isinstance(urdf, str) or not urdf:
        raise s.fail("robot.urdf", f"expected a file name, got {urdf!r}")
    end = robot.get("end_effector", GRIPPER)
    if end not in END_EFFECTORS:
        raise s.fail("robot.end_effector", f"{end!r} is not one of {', '.join(END_EFFECTORS)}")
    return ArmWorld(
        world=world,
        urdf=urdf,
        base=s.vec("robot.base", robot.get("base", [0, 0, 0]), 3),
        home=s.vec("robot.home", s.get("robot", robot, "home"), 7, -3.2, 3.2),
        table=tables[0],
        workspace_min=lo,
        workspace_max=hi,
        camera=_camera(s),
        end_effector=end,
    )


def _camera(s: _Sections) -> CameraSpec:
    c = s.section("camera")
    s.only("camera", c, {"eye", "target", "up", "fov_deg", "width", "height", "depth_noise_m", "seed"})
    return CameraSpec(
        eye=s.vec("camera.eye", s.get("camera", c, "eye"), 3),
        target=s.vec("camera.target", s.get("camera", c, "target"), 3),
        up=s.vec("camera.up", c.get("up", [1, 0, 0]), 3),
        fov_deg=s.num("camera.fov_deg", c.get("fov_deg", 60), 5, 170),
        width=int(s.num("camera.width", c.get("width", 160), 16, 1024)),
        height=int(s.num("camera.height", c.get("height", 160), 16, 1024)),
        depth_noise_m=s.num("camera.depth_noise_m", c.get("depth_noise_m", 0.002), 0, 0.1),
        seed=int(s.num("camera.seed", c.get("seed", 0), 0, 2**31)),
    )
