"""The arm's core for a real arm reached over ROS 2 (where the simulated arm's commands map).

The arm's side of ROS 2, as a ros2_control / MoveIt Servo arm has it:

- ``joint_states`` (sensor_msgs/JointState, in): names and positions; the state
  and the hold target come from it;
- ``target_pose`` (geometry_msgs/PoseStamped, out): MM ee {position}, the grasp
  point with the gripper pointing down, in ``--base-frame``; checked against the
  workspace box first (refused with cmd_rejected, as ArmCore refuses it);
- ``joint_trajectory`` (trajectory_msgs/JointTrajectory, out): SP home (the
  ``--home`` joint positions, reached in ``--home-s``) and a one-point "hold
  here" trajectory at the last measured positions whenever the arm must stop:
  deadman, e-stop, STOP, SP stop.

What does not map is refused with a reason (gripper, scan, pick: they need the
arm's own perception and gripper interfaces). The gate, deadman and e-stop are
RobotCore's. Inputs are stamped by the caller, so the core reads no clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from protocol.capabilities import vector
from protocol.messages import RobotCommand, RobotEvent

from .base import Rejected, RobotCore, command
from .params import RobotParams, param

CONTROL_HZ = 50.0
GRIPPER_DOWN = (1.0, 0.0, 0.0, 0.0)   # x, y, z, w: tool z pointing down
PANDA_HOME = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)


def _floats(text: str, n: int | None, flag: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"{flag} {text!r}: expected comma-separated numbers") from None
    if n is not None and len(vals) != n:
        raise ValueError(f"{flag} {text!r}: expected {n} numbers")
    if not all(math.isfinite(v) for v in vals):
        raise ValueError(f"{flag} {text!r}: numbers must be finite")
    return vals


def _workspace(text: str) -> tuple[float, ...]:
    box = _floats(text, 6, "--workspace")
    if not all(lo < hi for lo, hi in zip(box[:3], box[3:])):
        raise ValueError(f"--workspace {text!r}: each minimum must be below its maximum")
    return box


@dataclass(frozen=True)
class Ros2ArmParams(RobotParams):
    workspace: tuple = param((0.2, -0.5, 0.02, 0.8, 0.5, 0.8), "box (m, base frame) MM ee targets must lie in",
                             parse=_workspace, metavar="XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX")
    home: tuple = param(PANDA_HOME, "joint positions of SP home, in joint_states order (default: a Panda's)",
                        parse=lambda text: _floats(text, None, "--home"), metavar="Q1,...")
    home_s: float = param(3.0, "seconds to reach home", 0.0, 60.0, open_lo=True, metavar="S")


class Ros2ArmCore(RobotCore):
    kind = "arm"
    default_world = ""
    dt = 1.0 / CONTROL_HZ
    Params = Ros2ArmParams

    def __init__(self, rid: str, world=None, params: Ros2ArmParams | None = None):
        if world:
            raise ValueError("a ROS 2 arm's world is the one its topics come from: no --world")
        super().__init__(rid, params)
        prm = self.params
        self.lo, self.hi = np.array(prm.workspace[:3]), np.array(prm.workspace[3:])
        self.home, self.home_s = prm.home, prm.home_s
        self.names: tuple[str, ...] = ()
        self.positions: tuple[float, ...] = ()
        self.target: tuple[float, float, float] | None = None
        self.mode = "idle"
        self._out: list[tuple[str, Any]] = []
        self._events: list[RobotEvent] = []
        self.joint_msgs = 0
        self.holding = False     # a hold was sent and nothing moved the arm since

    # -- inputs --------------------------------------------------------------
    def joint_state(self, names, positions, now_ns: int) -> None:
        self.names, self.positions = tuple(names), tuple(float(p) for p in positions)
        self.joint_msgs += 1

    # -- RobotCore hooks -----------------------------------------------------
    # no gripper, camera or pick interface on this backend: its capabilities say so
    @command("MM", "ee", continuous=True, args={"position": vector(3, -10.0, 10.0, doc="m, base frame")})
    def _mm_ee(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        target = np.asarray(cmd.args["position"], float)
        if (target < self.lo).any() or (target > self.hi).any():
            raise Rejected(f"workspace: target {np.round(target, 3).tolist()} is outside the box "
                           f"{self.lo.tolist()} .. {self.hi.tolist()}")
        self.target, self.mode, self.holding = tuple(target.tolist()), "mm", False
        self._out.append(("pose", self.target))
        return self._flush()

    @command("SP", "home")
    def _sp_home(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        if len(self.home) != len(self.names):
            raise Rejected(f"home: {len(self.home)} joint positions for {len(self.names)} joints in "
                           "joint_states (none yet?)" if self.names else "home: no joint_states yet")
        self.target, self.mode, self.holding = None, "sp:home", False
        self._out.append(("trajectory", (self.names, self.home, self.home_s)))
        self._events.append(self.event("procedure_started", "home", procedure="home"))
        return self._flush()

    @command("SP", "stop")
    def _sp_stop(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        self.halt("stop")
        self._events.append(self.event("procedure_done", "stop", procedure="stop"))
        return self._flush()

    def halt(self, reason: str) -> None:
        """Hold where the joints are now (a one-point trajectory at the measured positions)."""
        self.target = None
        self.mode = "estop" if reason == "estop" else "stopped"
        if self.names and not self.holding:
            self.holding = True
            self._out.append(("trajectory", (self.names, self.positions, 0.0)))

    def physics_step(self, now_ns: int) -> list[RobotEvent]:
        return self._flush()

    def _flush(self) -> list[RobotEvent]:
        out, self._events = self._events, []
        return out

    def outputs(self) -> list[tuple[str, Any]]:
        """What to publish now: ("pose", xyz) and ("trajectory", (names, positions, seconds))."""
        out, self._out = self._out, []
        return out

    def state_fields(self) -> dict[str, Any]:
        pose = (*(self.target or (0.0, 0.0, 0.0)), math.pi, 0.0, 0.0)
        return {"mode": self.mode, "pose": pose, "joints": self.positions[:64],
                "extra": {"backend": "ros2", "joint_names": list(self.names),
                          "pose_is": "last target" if self.target else "unknown (no FK on this backend)"}}

    def status_fields(self) -> dict[str, Any]:
        return {"joint_states": self.joint_msgs, "joints": list(self.positions), "target": self.target,
                "workspace": [self.lo.tolist(), self.hi.tolist()]}
