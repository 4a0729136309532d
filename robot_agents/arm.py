"""The arm's pure core (seed 000 §V, Table I): a Panda beside a table with guarded autonomy.

Commands (what ``apply`` accepts; everything else is refused with a reason):
- MM ee {position}: grasp point target through IK, gripper down (continuous, deadman)
- MM gripper {closure} / FSM gripper {closure}: 0 open .. 1 closed
- MM joints {servo_deg}: seed 004's six servo angles (90° = home): servo 0 base -> joint 1,
  1 arm tilt -> joint 2, 2 extension -> joint 4, 3 wrist rotation -> joint 7, 4 wrist
  pitch -> joint 6, each home + (angle - 90°); servo 5 the gripper, closure = angle / 140°
- MM human_arm {angles, rates, accelerations}: seed 001's joint mimicry: a person's arm
  angles Tn, j1, j2, j3 set joints 1, 2, 4, 6 (HUMAN_ARM_JOINTS), their desired speeds and
  accelerations the trajectory the joint controller follows (ArmSim.follow)
- FSM delta {dp, drot}: move the tool frame {T} by dp (m, base frame) and turn it by the
  base-frame rotation vector drot (R_TB <- exp(drot) R_TB, seed 002 §2.2.3): all three axes
- SP scan: a segmented depth image of the table -> a Perception message
- SP grasp_a / grasp_b: finger configuration A (closing across y) or B (across x, wrist turned)
- SP open / close / home / stop; SP put_down {position (optional)}: default the pick spot
- PG pick {object_id}: approach, grasp, lift, hold 2 s, one retry (arm_pick.py)
- PG goal {position}: a guarded Cartesian move of the grasp point there

The end effector is the world's: the Panda's gripper (table.yaml) or the
five-fingered hand on its flange (table_hand.yaml), which the FSM teleoperates
and opens / closes but which has no grasp procedures (pick, put_down, grasp_a/b).

Guards: the workspace box and the table top (targets refused with cmd_rejected),
joint limits (IK solutions clamped), joint speed (rate-limited targets, and a
halt if a joint runs faster than its limit allows), and a halt on any
unexpected contact (an arm link touching anything; a finger touching the table,
or an object other than the one being picked or held).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

from protocol.capabilities import number, string, vector
from protocol.frames import HUMAN_ARM_ANGLES
from protocol.messages import Perception, RobotCommand, RobotEvent

from .arm_control import CONTROLLERS
from .arm_motion import Motion, ProcedureFailed, gripper, move_ee, move_joints
from .arm_perception import TableCamera
from .arm_pick import TOUCH_N, Grasp, choose_yaw, pick, put_down
from .arm_sim import ARM_JOINTS, ArmSim, down_orientation
from .arm_world import ArmWorld, arm_world
from .base import Rejected, RobotCore, command
from .params import RobotParams, param
from .world import World

GRASP_YAW = {"grasp_a": 0.0, "grasp_b": math.pi / 2}
TABLE_CLEARANCE = 0.01  # m: the grasp point may not be commanded closer than this to the table top
OVERSPEED = 1.6  # a joint faster than this times the limit is being pushed, not driven
GRIPPER_ONLY = ("put_down", "grasp_a", "grasp_b", "pick")  # grasp procedures made for the gripper
# seed 004 §2.4.3 servo -> (Panda joint, sign): the 5R arm's base, tilt, extension, wrist rotation, pitch
SERVO_JOINTS = ((0, 1.0), (1, -1.0), (3, 1.0), (6, 1.0), (5, 1.0))
SERVO_GRIPPER_CLOSED_DEG = 140.0  # seed 004's gripper clamp: 0 open .. 140 closed
# seed 001's arm angles -> (Panda joint, sign, offset rad): joint = sign * angle + offset. The
# human elbow's interior angle j2 (π straight) bends joint 4 over its whole range, -π..0; the
# wrist j3 (π in line) bends joint 6 up from its home, 1.8, to its limit, 3.82 (at j3 = 0.96);
# joints 3, 5 and 7 stay at home. The arm's joint limits clip the rest.
HUMAN_ARM_JOINTS = {"Tn": (0, 1.0, 0.0), "j1": (1, -1.0, 0.0), "j2": (3, 1.0, -math.pi),
                    "j3": (5, -1.0, math.pi + 1.8)}
POSITION = vector(3, -10.0, 10.0, doc="grasp point in the world frame, m")
CLOSURE = number(0.0, 1.0, doc="0 open .. 1 closed")


def human_arm_targets(angles, home) -> np.ndarray:
    """The Panda's 7 joint targets: home, with the mapped joints set from (Tn, j1, j2, j3)."""
    out = np.array(home, float)
    for name, angle in zip(HUMAN_ARM_ANGLES, angles):
        joint, sign, offset = HUMAN_ARM_JOINTS[name]
        out[joint] = sign * angle + offset
    return out


def human_arm_rates(rates) -> np.ndarray:
    """The 7 joints' speeds (or accelerations) from the angles' own: zero on the joints left at home."""
    out = np.zeros(len(ARM_JOINTS))
    for name, rate in zip(HUMAN_ARM_ANGLES, rates):
        joint, sign, _offset = HUMAN_ARM_JOINTS[name]
        out[joint] = sign * rate
    return out


@dataclass(frozen=True)
class ArmParams(RobotParams):
    max_joint_speed: float = param(1.5, "arm joint speed limit, rad/s", 0.0, 10.0, open_lo=True,
                                   metavar="RAD_S")
    arm_control: str = param("position", "joint controller: position (PyBullet's motors) or sliding-mode "
                                         "(torque mode, seed 001 eq. 16)", parse=lambda v: _controller(v),
                             metavar="|".join(sorted(CONTROLLERS)))


def _controller(name: str) -> str:
    if name not in CONTROLLERS:
        raise ValueError(f"arm control: {name!r} is not one of {', '.join(sorted(CONTROLLERS))}")
    return name


class ArmCore(RobotCore):
    kind = "arm"
    default_world = "table.yaml"
    Params = ArmParams
    bench_commands = (("PG", "pick", {"object_id": "can"}),)  # look, pick, hold: the arm at work

    def __init__(self, rid: str, world: World | str | Path | None = None, params: ArmParams | None = None):
        super().__init__(rid, params)
        if not isinstance(world, World):
            world = World.load(world or self.default_world)
        self.world: ArmWorld = arm_world(world)
        self.sim = ArmSim(self.world, self.params.max_joint_speed, self.params.arm_control)
        self.camera = TableCamera(self.sim.client, self.world)
        self.classes = {o.id: o.cls for o in self.world.objects}
        self.perceived: dict[str, dict] = {}
        self.grasp_type = "grasp_a"
        self.ee_target: np.ndarray | None = None
        self.ee_orn: Rotation | None = None  # FSM-turned tool orientation; None: pointing down at the grasp yaw
        self.held: Grasp | None = None
        self._picking = ""
        self.last_pick_spot: np.ndarray | None = None
        self.procedure: Motion | None = None
        self.procedure_name = ""
        self._on_done: Callable[[Any], list[RobotEvent]] = lambda _r: []
        self.mode = "idle"
        self.guard = "ok"
        self._contacts: frozenset = frozenset()
        self._pending: list[RobotEvent] = []
        self._perception: Perception | None = None
        self.results: dict[str, Any] = {}

    def event(self, name: str, detail: str = "", /, **data: Any) -> RobotEvent:
        # positional-only, so data may carry a field called "name" (cmd_rejected does)
        return RobotEvent(t_ns=self.now_ns, event=name, detail=detail, data=data)

    # -- commands: each @command declares a capability and handles it -------------------
    @command("MM", "ee", continuous=True, args={"position": POSITION},
             doc="end-effector mimicry: grasp point target through IK, gripper down (seed 000 §IV-A)")
    def _mm_ee_cmd(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        return self._mm_ee(np.array(cmd.args["position"]))

    @command("MM", "gripper", continuous=True, args={"closure": CLOSURE})
    @command("FSM", "gripper", continuous=True, args={"closure": CLOSURE}, doc="seed 002 G12")
    def _gripper(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        self.sim.set_gripper(cmd.args["closure"])
        return []

    @command("FSM", "delta", continuous=True,
             args={"dp": vector(3, -1.0, 1.0, doc="m, base frame"), "drot": vector(3, -3.2, 3.2, doc="rad")},
             doc="seed 002 §2.3: move the target by dp and turn the tool by the rotation vector drot")
    def _fsm_delta_cmd(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        return self._fsm_delta(np.array(cmd.args["dp"]), np.array(cmd.args["drot"]))

    @command("MM", "joints", continuous=True,
             args={"servo_deg": vector(6, 0.0, 180.0, doc="seed 004: servos 0-4 of the 5R arm + the gripper")},
             doc="seed 004 §2.4.3: servo angles mapped onto the Panda's joints")
    def _mm_joints(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        return self._servos(cmd.args["servo_deg"])

    @command("MM", "human_arm", continuous=True,
             args={"angles": vector(4, 0.0, math.pi, doc=f"seed 001 eqs. 6-9: {', '.join(HUMAN_ARM_ANGLES)}, rad"),
                   "rates": vector(4, required=False, doc="their desired speeds, rad/s (default 0)"),
                   "accelerations": vector(4, required=False, doc="their desired accelerations, rad/s^2 (default 0)")},
             doc="seed 001 §II joint mimicry: a person's arm angles onto joints 1, 2, 4, 6; speeds and "
                 "accelerations feed the joint controller's desired trajectory")
    def _mm_human_arm(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        events = self._preempt("MM")
        still = (0.0,) * len(HUMAN_ARM_ANGLES)
        self.sim.follow(human_arm_targets(cmd.args["angles"], self.world.home),
                        human_arm_rates(cmd.args.get("rates", still)),
                        human_arm_rates(cmd.args.get("accelerations", still)))
        self.ee_target, self.ee_orn = None, None
        self.mode = "mm"
        return events

    @command("PG", "pick", args={"object_id": string(max_len=64, doc="an object of the last scan")},
             doc="approach, grasp, lift, hold 2 s, one retry (seed 000 §IV-D)")
    def _pg_pick(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        self._gripper_only(cmd.name)
        return self._pick(cmd.args["object_id"])

    def _gripper_only(self, name: str) -> None:
        if self.sim.hand and name in GRIPPER_ONLY:
            raise Rejected(f"{name}: the dexterous hand on this arm has no grasp procedures; "
                           "teleoperate it (FSM) and open / close it")

    @command("PG", "goal", args={"position": POSITION}, doc="a guarded Cartesian move of the grasp point")
    def _pg_goal(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        target = self._checked_target(np.array(cmd.args["position"]))
        return self._start("goal", move_ee(self.sim, target, self._yaw()), self._goal_done(target))

    def _yaw(self) -> float:
        return GRASP_YAW[self.grasp_type]

    def _orientation(self) -> tuple[float, ...]:
        """The tool frame's commanded orientation (quaternion x, y, z, w)."""
        return tuple(self.ee_orn.as_quat()) if self.ee_orn is not None else down_orientation(self._yaw())

    def _servos(self, servo_deg) -> list[RobotEvent]:
        """Seed 004's joint-level mapping: each servo angle moves its joint from home."""
        events = self._preempt("MM")
        q = np.array(self.world.home, float)
        for (joint, sign), angle in zip(SERVO_JOINTS, servo_deg[:5]):
            q[joint] += sign * np.radians(angle - 90.0)
        self.sim.set_goal(q)  # clamped to the joint limits there
        self.sim.set_gripper(servo_deg[5] / SERVO_GRIPPER_CLOSED_DEG)
        self.ee_target, self.ee_orn = None, None
        self.mode = "mm"
        return events

    def _fsm_delta(self, dp: np.ndarray, drot: np.ndarray) -> list[RobotEvent]:
        """Seed 002 §2.2.3: q_B <- q_B + dp_B and R_TB <- exp(drot_B) R_TB, from the last target
        (not the measured pose, so small steps do not drift with the tracking error)."""
        base = self.ee_target if self.ee_target is not None else self.sim.ee_pose()[0]
        target = self._checked_target(base + dp)
        turned = Rotation.from_rotvec(drot) * Rotation.from_quat(self._orientation())
        events = self._mm_ee(target, turned)
        self.mode = "fsm"
        return events

    def _checked_target(self, target: np.ndarray) -> np.ndarray:
        lo, hi = np.array(self.world.workspace_min), np.array(self.world.workspace_max)
        if np.any(target < lo) or np.any(target > hi):
            raise Rejected(f"workspace: target {np.round(target, 3).tolist()} is outside the box "
                           f"{list(self.world.workspace_min)} .. {list(self.world.workspace_max)}")
        if target[2] < self.world.table_top + TABLE_CLEARANCE and self._over_table(target):
            raise Rejected(f"table: target z {target[2]:.3f} is less than {TABLE_CLEARANCE} m "
                           f"above the table top at {self.world.table_top:.3f}")
        return target

    def _over_table(self, xy) -> bool:
        c, s = self.world.table_box.center, self.world.table_box.size
        return abs(xy[0] - c[0]) <= s[0] / 2 + 0.05 and abs(xy[1] - c[1]) <= s[1] / 2 + 0.05

    def _mm_ee(self, target: np.ndarray, orientation: Rotation | None = None) -> list[RobotEvent]:
        target = self._checked_target(target)
        events = self._preempt("MM")
        self.ee_target = target
        if orientation is not None:
            self.ee_orn = orientation
        self.sim.set_goal(self.sim.ik(target, self._orientation()))
        self.mode = "mm"
        return events

    @command("SP", "stop")
    def _sp_stop(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        self.halt("stop")
        return self._flush()

    @command("SP", "scan", doc="a segmented depth image of the table -> a Perception message")
    def _sp_scan(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        return self._scan()

    @command("SP", "grasp_a", doc="finger configuration A: closing across y")
    @command("SP", "grasp_b", doc="finger configuration B: closing across x, wrist turned")
    def _sp_grasp_type(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        self._gripper_only(cmd.name)
        self.grasp_type = cmd.name
        here = self.sim.ee_pose()[0]
        return self._start(cmd.name, move_ee(self.sim, here, self._yaw()), lambda _r: [])

    @command("SP", "open")
    @command("SP", "close")
    def _sp_gripper(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        return self._start(cmd.name, gripper(self.sim, 0.0 if cmd.name == "open" else 1.0), lambda _r: [])

    @command("SP", "home")
    def _sp_home(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        return self._start(cmd.name, move_joints(self.sim, self.world.home), lambda _r: [])

    @command("SP", "put_down", args={"position": vector(3, -10.0, 10.0, required=False,
                                                        doc="where (z ignored); default the pick spot")})
    def _sp_put_down(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        return self._put_down(cmd.args.get("position"))

    def _scan(self) -> list[RobotEvent]:
        def look() -> Motion:
            yield from self._look()
            return self.perceived
        return self._start("scan", look(), lambda _r: [])

    def _look(self) -> Motion:
        """Out of the camera's view (home), then one segmented depth image -> perception."""
        if np.abs(self.sim.joints() - np.array(self.world.home)).max() > 0.05:
            yield from move_joints(self.sim, self.world.home)
        held = self.held.object_id if self.held else None  # in the fingers, not on the table
        objects = self.camera.scan({i: b for i, b in self.sim.objects.items() if i != held}, self.classes)
        self.perceived = {o["id"]: o for o in objects}
        self._perception = Perception(t_ns=self.now_ns, frame="world", objects=tuple(objects))
        self._emit("mode", f"scan found {len(objects)} objects", scan=tuple(o["id"] for o in objects))

    def _pick(self, oid: str) -> list[RobotEvent]:
        if self.held is not None:
            raise Rejected(f"already holding {self.held.object_id}; put it down first")
        if self.perceived and oid not in self.perceived:  # never scanned: the pick looks first
            raise Rejected(f"no object {oid!r} in the last scan (seen: {', '.join(self.perceived)})")
        other = "grasp_b" if self.grasp_type == "grasp_a" else "grasp_a"

        def look() -> Motion:
            yield from self._look()  # look again: objects may have moved since the last scan
            return self.perceived.get(oid)

        def grasp_yaw(estimate: dict) -> float:
            others = [o for i, o in self.perceived.items() if i != oid]
            return choose_yaw(estimate, self._yaw(), GRASP_YAW[other], others)

        def done(grasp: Grasp) -> list[RobotEvent]:
            self.held, self.last_pick_spot = grasp, grasp.pick_spot
            self.results["last_pick"] = {"object_id": oid, "lift_m": round(grasp.lift_m, 4),
                                         "attempts": grasp.attempts}
            return []

        self._picking = oid
        return self._start("pick", pick(self.sim, oid, look, grasp_yaw, self._emit), done, object_id=oid)

    def _put_down(self, position) -> list[RobotEvent]:
        if self.held is None:
            raise Rejected("put_down: nothing is held")
        if position is None:
            spot = self.last_pick_spot
        else:
            spot = np.array(position)
            spot[2] = self.world.table_top + TABLE_CLEARANCE
            self._checked_target(spot)
        grasp = self.held
        size = self.perceived.get(grasp.object_id, {}).get("size") or self._true_size(grasp.object_id)

        def done(rest: np.ndarray) -> list[RobotEvent]:
            self.held = None
            err = float(np.linalg.norm(rest[:2] - spot[:2]))
            self.results["last_place"] = {"object_id": grasp.object_id, "error_m": round(err, 4)}
            return [self.event("placed", f"{grasp.object_id} placed {err * 100:.1f} cm from the spot",
                               object_id=grasp.object_id, position=tuple(float(v) for v in rest),
                               target=tuple(float(v) for v in spot[:2]), error_m=err)]

        return self._start("put_down", put_down(self.sim, grasp, spot, size), done,
                           object_id=grasp.object_id)

    def _true_size(self, oid: str) -> tuple:
        return next(o.size for o in self.world.objects if o.id == oid)

    def _goal_done(self, target: np.ndarray) -> Callable[[Any], list[RobotEvent]]:
        def done(_r: Any) -> list[RobotEvent]:
            self.ee_target = target
            return [self.event("goal_reached", "grasp point at the goal", position=tuple(target))]
        return done

    # -- procedures ------------------------------------------------------------
    def _start(self, name: str, gen: Motion, on_done: Callable[[Any], list[RobotEvent]],
               **data: Any) -> list[RobotEvent]:
        events = self._preempt(name)
        self.ee_target, self.ee_orn = None, None  # a procedure moves the arm: FSM steps start afresh
        self.procedure, self.procedure_name, self._on_done = gen, name, on_done
        self.mode = name
        return events + [self.event("procedure_started", name, procedure=name, **data)]

    def _preempt(self, by: str) -> list[RobotEvent]:
        if self.procedure is None:
            return []
        name = self.procedure_name
        self.procedure = None
        return [self.event("procedure_failed", f"{name} preempted by {by}", procedure=name,
                           reason=f"preempted by {by}")]

    def _advance(self) -> None:
        name = self.procedure_name
        try:
            next(self.procedure)
        except StopIteration as stop:
            self.procedure, self.mode = None, "idle"
            self._pending += self._on_done(stop.value)
            self._pending.append(self.event("procedure_done", name, procedure=name))
        except ProcedureFailed as e:
            self.procedure, self.mode = None, "idle"
            self.sim.halt_motion()
            self._pending.append(self.event("procedure_failed", f"{name}: {e}", procedure=name, reason=str(e)))

    def _emit(self, name: str, detail: str, **data: Any) -> None:
        self._pending.append(self.event(name, detail, **data))

    def _flush(self) -> list[RobotEvent]:
        out, self._pending = self._pending, []
        return out

    # -- RobotCore hooks ---------------------------------------------------------
    def halt(self, reason: str) -> None:
        if self.procedure is not None:
            self._pending.append(self.event("procedure_failed", f"{self.procedure_name} stopped: {reason}",
                                            procedure=self.procedure_name, reason=reason))
            self.procedure = None
        self.sim.halt_motion()
        self.ee_target = None
        self.mode = "stopped" if reason != "estop" else "estop"

    def physics_step(self, now_ns: int) -> list[RobotEvent]:
        if self.procedure is not None:
            self._advance()
        self.sim.step()
        self._guards()
        return self._flush()

    def _guards(self) -> None:
        may_touch = self._may_touch()
        unexpected = frozenset((link, other) for link, other, _f in self.sim.contacts()
                               if link not in self.sim.finger_joints or other not in may_touch)
        new = unexpected - self._contacts
        self._contacts = unexpected
        if new:
            what = ", ".join(f"link {link} with {other}" for link, other in sorted(new))
            self.halt("contact")
            self.guard = f"contact: {what}"
            self._emit("guard_tripped", f"unexpected contact: {what}", guard="contact",
                       touched=sorted({other for _link, other in new}))
        elif not unexpected and self.guard.startswith("contact"):
            self.guard = "ok"
            self._emit("guard_cleared", "no unexpected contact", guard="contact")
        if self.sim.steps % 8 == 0:
            self._check_held()
            fastest = float(np.abs(self.sim.joint_speeds()).max())
            if fastest > OVERSPEED * self.sim.max_joint_speed:
                self.halt("overspeed")
                self.guard = "overspeed"
                self._emit("guard_tripped", f"a joint moved at {fastest:.2f} rad/s", guard="overspeed")

    def _check_held(self) -> None:
        """An object let go outside put_down (the operator opened the gripper) is no longer held."""
        if self.held is None or self.procedure is not None:
            return
        oid = self.held.object_id
        if max(self.sim.finger_contacts(oid)) < TOUCH_N:
            self.held = None
            self._emit("grasp_result", f"{oid} left the fingers", object_id=oid, success=False,
                       reason="released")

    def _may_touch(self) -> set[str] | dict:
        """What the fingers may touch: the object being picked or held, else any object
        (the operator closing the gripper on something in MM mode)."""
        if self.held is not None:
            return {self.held.object_id}
        if self.procedure is not None and self.procedure_name == "pick":
            return {self._picking}
        return self.sim.objects

    def grasp_force(self) -> float:
        """Normal force (N) both fingers press on whatever object they hold (seed 001: haptic cue)."""
        return float(sum(sum(self.sim.finger_contacts(oid)) for oid in self.sim.objects))

    def state_fields(self) -> dict[str, Any]:
        pos, orn = self.sim.ee_pose()
        fingers = self.sim.fingers()
        return {
            "pose": (*(float(v) for v in pos), *p.getEulerFromQuaternion(orn)),
            "joints": (*(float(q) for q in self.sim.joints()), *(float(f) for f in fingers)),
            "mode": self.mode,
            "guard": self.guard,
            "extra": {
                "gripper_closure": round(self.sim.gripper_closure(), 4),
                "end_effector": "dexterous_hand" if self.sim.hand else "gripper",
                "grasp_type": self.grasp_type,
                "grasp_force_n": round(self.grasp_force(), 3),
                "held": self.held.object_id if self.held else "",
                "procedure": self.procedure_name if self.procedure is not None else "",
            },
        }

    def perception(self, now_ns: int) -> Perception | None:
        out, self._perception = self._perception, None
        return out

    def status_fields(self) -> dict[str, Any]:
        return {
            "grasp_type": self.grasp_type,
            "arm_control": self.sim.drive.control,
            "held": self.held.object_id if self.held else "",
            "procedure": self.procedure_name if self.procedure is not None else "",
            "perceived": sorted(self.perceived),
            "camera_renders": self.camera.renders,
            **self.results,
        }

    def close(self) -> None:
        self.sim.close()
