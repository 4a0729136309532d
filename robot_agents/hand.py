"""The prosthetic hand's pure core (seed 000 §V, Table I): five fingers, one DOF each.

Fingers in protocol order: f1 index, f2 middle, f3 thumb, f45 ring + little
(two joints driven together: seed 000 grouped them for classification and
control). A closure c in 0..1 is the joint angle c * CLOSED_RAD.

Commands: MM fingers {closure [f1, f2, f3, f45]} (proportional closure,
continuous: the deadman holds the fingers where they are), MM gripper {closure}
(all fingers alike), SP open / close / stop, STOP.

Force limit: each finger's contact normal force is measured every step; a
finger pressing at its limit is not driven further closed (its command is
held at its measured angle), so closing on an object stops at the limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import pybullet as p

from protocol.capabilities import number, vector
from protocol.messages import RobotCommand, RobotEvent
from protocol.schema import Float, Vec

from .base import RobotCore, command
from .params import RobotParams, param
from .world import World

URDF = Path(__file__).parent / "urdf" / "hand.urdf"
GROUPS = ("f1", "f2", "f3", "f45")
JOINTS_OF = {"f1": (0,), "f2": (1,), "f3": (2,), "f45": (3, 4)}  # hand.urdf joint indices
CLOSED_RAD = 1.6
RELAX_RAD = 0.03  # how far a finger pressing at twice its limit gives way per step
FINGER_SPEED = 3.0  # rad/s: open to closed in about half a second
DEFAULT_FORCE_LIMIT = 4.0  # N per finger
TORQUE_LEVER_M = 0.06  # motor torque cap = force limit x this lever (about a finger's length)
ForceLimit = Float(0.1, 100.0)


class HandSection(msgspec.Struct, forbid_unknown_fields=True):
    """The world file's ``hand`` section."""

    base: Vec(3, -1e3, 1e3) = (0.0, 0.0, 0.0)
    force_limit_n: ForceLimit = DEFAULT_FORCE_LIMIT


@dataclass(frozen=True)
class HandParams(RobotParams):
    force_limit: float | None = param(None, "per-finger force limit in N (default: the world file's, else 4)",
                                      0.1, 100.0, parse=float, metavar="N")


class HandCore(RobotCore):
    kind = "hand"
    default_world = "hand.yaml"
    Params = HandParams
    bench_commands = (("SP", "close", {}),)

    def __init__(self, rid: str, world: World | str | Path | None = None, params: HandParams | None = None):
        super().__init__(rid, params)
        force_limit_n = self.params.force_limit
        self.world = world if isinstance(world, World) else World.load(world or self.default_world)
        section = self.world.spec.section("hand", HandSection, HandSection())
        # the command line's limit (range-checked by HandParams) overrides the world's
        self.force_limit = section.force_limit_n if force_limit_n is None else force_limit_n
        base = section.base
        self.client = self.world.p._client
        self.body = p.loadURDF(str(URDF), base, useFixedBase=True, physicsClientId=self.client)
        self.n_joints = p.getNumJoints(self.body, physicsClientId=self.client)
        for j in range(self.n_joints):
            p.changeDynamics(self.body, j, lateralFriction=1.0, physicsClientId=self.client)
        self.goal = np.zeros(self.n_joints)  # joint angles asked for (rad)
        self.cmd = np.zeros(self.n_joints)  # rate-limited command the motors follow
        self.limited = np.zeros(self.n_joints, bool)
        self.forces = np.zeros(self.n_joints)
        self.mode = "open"

    def event(self, name: str, detail: str = "", /, **data: Any) -> RobotEvent:
        # positional-only, so data may carry a field called "name" (cmd_rejected does)
        return RobotEvent(t_ns=self.now_ns, event=name, detail=detail, data=data)

    # -- commands: each @command declares a capability and handles it -------------------
    @command("MM", "fingers", continuous=True,
             args={"closure": vector(len(GROUPS), 0.0, 1.0, doc="f1, f2, f3, f45 (ring + little), 0 open .. 1 closed")},
             doc="proportional closure per finger group (seed 000 §V)")
    def _mm_fingers(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        self.set_closure(cmd.args["closure"])
        self.mode = "mm"
        return []

    @command("MM", "gripper", continuous=True, args={"closure": number(0.0, 1.0)},
             doc="every finger alike")
    def _mm_gripper(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        self.set_closure([cmd.args["closure"]] * len(GROUPS))
        self.mode = "mm"
        return []

    @command("SP", "open")
    @command("SP", "close", doc="close until each finger meets its force limit")
    def _sp_open_close(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        self.set_closure([0.0 if cmd.name == "open" else 1.0] * len(GROUPS))
        self.mode = cmd.name
        return [self.event("procedure_started", cmd.name, procedure=cmd.name)]

    @command("SP", "stop", doc="hold the fingers where they are")
    def _sp_stop(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        self.halt("stop")
        return []

    def set_closure(self, closure) -> None:
        """[f1, f2, f3, f45] in 0..1 -> joint goals; f45 drives both the ring and little joints."""
        for group, c in zip(GROUPS, closure):
            for j in JOINTS_OF[group]:
                self.goal[j] = CLOSED_RAD * min(1.0, max(0.0, float(c)))

    # -- RobotCore hooks ---------------------------------------------------------
    def halt(self, reason: str) -> None:
        # hold where the fingers are, not where their lagging command already was
        self.cmd = self.joint_angles()
        self.goal = self.cmd.copy()
        self.mode = "stopped" if reason != "estop" else "estop"

    def physics_step(self, now_ns: int) -> list[RobotEvent]:
        q = self.joint_angles()
        self.forces = self.finger_forces()
        step = np.clip(self.goal - self.cmd, -FINGER_SPEED * self.dt, FINGER_SPEED * self.dt)
        self.cmd = self.cmd + step
        # at the force limit a finger may open but not close further than where it is;
        # above it, it gives way in proportion to the excess (the others squeeze the object too)
        self.limited = (self.forces >= self.force_limit) & (self.cmd > q - RELAX_RAD)
        give = RELAX_RAD * np.clip(self.forces / self.force_limit - 1.0, 0.0, 1.0)
        self.cmd = np.where(self.limited, np.minimum(self.cmd, q - give), self.cmd)
        # the motor's torque is bounded too, so a stall between steps cannot crush the object
        p.setJointMotorControlArray(self.body, range(self.n_joints), p.POSITION_CONTROL,
                                    targetPositions=list(self.cmd),
                                    forces=[self.force_limit * TORQUE_LEVER_M] * self.n_joints,
                                    physicsClientId=self.client)
        p.stepSimulation(physicsClientId=self.client)
        return []

    def joint_angles(self) -> np.ndarray:
        return np.array([s[0] for s in p.getJointStates(self.body, range(self.n_joints),
                                                        physicsClientId=self.client)])

    def finger_forces(self) -> np.ndarray:
        """Normal force (N) on each finger link from anything it touches."""
        out = np.zeros(self.n_joints)
        for c in p.getContactPoints(bodyA=self.body, physicsClientId=self.client):
            if c[3] >= 0 and c[2] != self.body:
                out[c[3]] += c[9]
        return out

    def closures(self) -> list[float]:
        """Measured closure per group, [f1, f2, f3, f45] (f45: the mean of its two joints)."""
        q = self.joint_angles() / CLOSED_RAD
        return [float(np.mean(q[list(JOINTS_OF[g])])) for g in GROUPS]

    def group_forces(self) -> list[float]:
        return [float(max(self.forces[j] for j in JOINTS_OF[g])) for g in GROUPS]

    def state_fields(self) -> dict[str, Any]:
        return {
            "pose": (0.0,) * 6,
            "joints": tuple(round(c, 4) for c in self.closures()),
            "mode": self.mode,
            "guard": "force_limit" if self.limited.any() else "ok",
            "extra": {
                "closure_goal": [round(float(np.mean(self.goal[list(JOINTS_OF[g])])) / CLOSED_RAD, 4)
                                 for g in GROUPS],
                "finger_force_n": [round(f, 3) for f in self.group_forces()],
                "force_limit_n": self.force_limit,
                "at_limit": tuple(g for g in GROUPS if any(self.limited[j] for j in JOINTS_OF[g])),
            },
        }

    def status_fields(self) -> dict[str, Any]:
        return {"closure": [round(c, 3) for c in self.closures()],
                "finger_force_n": [round(f, 2) for f in self.group_forces()],
                "force_limit_n": self.force_limit}

    def close(self) -> None:
        self.world.close()
