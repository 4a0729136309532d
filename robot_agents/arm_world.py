"""The arm's own sections of a world file (robot, workspace, camera), checked.

The shared loader (world.py) builds the table and the objects; this module
reads what only the arm needs from ``WorldSpec.sections``, each section declared
once as a Struct; problems name file, line and field, e.g.
``table.yaml:18: workspace.min[2]: ...``.
"""

from __future__ import annotations

from dataclasses import dataclass

import msgspec

from protocol.schema import Float, Int, Name, OneOf, Vec

from .world import World

DEFAULT_URDF = "franka_panda/panda.urdf"
GRIPPER, DEXTEROUS_HAND = "gripper", "dexterous_hand"
END_EFFECTORS = (GRIPPER, DEXTEROUS_HAND)  # seed 002 §3.1: the two end effectors


class CameraSpec(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The world file's ``camera`` section."""

    eye: Vec(3, -1e3, 1e3)
    target: Vec(3, -1e3, 1e3)
    up: Vec(3, -1e3, 1e3) = (1.0, 0.0, 0.0)
    fov_deg: Float(5.0, 170.0) = 60.0
    width: Int(16, 1024) = 160
    height: Int(16, 1024) = 160
    depth_noise_m: Float(0.0, 0.1) = 0.002
    seed: Int(0, 2**31) = 0


class RobotSection(msgspec.Struct, forbid_unknown_fields=True):
    """The world file's ``robot`` section: the arm's URDF, base position and home joint angles (rad)."""

    home: Vec(7, -3.2, 3.2)
    urdf: Name(1024) = DEFAULT_URDF
    base: Vec(3, -1e3, 1e3) = (0.0, 0.0, 0.0)
    end_effector: OneOf(END_EFFECTORS) = GRIPPER  # the Panda's gripper, or the hand on its flange


class WorkspaceSection(msgspec.Struct, forbid_unknown_fields=True):
    min: Vec(3, -1e3, 1e3)
    max: Vec(3, -1e3, 1e3)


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


def arm_world(world: World) -> ArmWorld:
    spec = world.spec
    robot = spec.section("robot", RobotSection)
    ws = spec.section("workspace", WorkspaceSection)
    if any(a >= b for a, b in zip(ws.min, ws.max)):
        raise spec.where.error(["workspace"], f"min {list(ws.min)} must be below max {list(ws.max)} on every axis")
    tables = [b.id for b in spec.statics if b.role == "table"]
    if not tables:
        raise spec.where.error(["table"], "an arm world needs a table")
    return ArmWorld(world=world, urdf=robot.urdf, base=robot.base, home=robot.home, table=tables[0],
                    workspace_min=ws.min, workspace_max=ws.max, camera=spec.section("camera", CameraSpec),
                    end_effector=robot.end_effector)
