"""The checks a demo step can ask for, each judged on what the fleet published.

A check gets the :class:`Evidence` of its step's time span and the step's
parameters, and returns (ok, measures, detail). Measures are the numbers the
report shows (goal error, minimum clearance, lift height, finger closures,
turn error); detail says in words why a step failed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from scipy.spatial.transform import Rotation

from protocol.frames import orientation
from protocol.messages import InterpreterState, Message, Perception, RobotCommand, RobotEvent, RobotState


@dataclass
class Record:
    recv_ns: int
    key: str
    msg: Message


class Evidence:
    """What the fleet published between two source times (message t_ns)."""

    def __init__(self, records: list[Record], keys, t_from_ns: int, t_to_ns: int):
        self.keys = keys
        self.t_from_ns, self.t_to_ns = t_from_ns, t_to_ns
        self.all = records
        self.records = [r for r in records if t_from_ns <= r.msg.t_ns <= t_to_ns]

    def _on(self, key: str, kind: type) -> list:
        return [r.msg for r in self.records if r.key == key and isinstance(r.msg, kind)]

    def states(self, robot: str) -> list[RobotState]:
        return self._on(self.keys.robot_state(robot), RobotState)

    def events(self, robot: str, *names: str) -> list[RobotEvent]:
        evs = self._on(self.keys.robot_event(robot), RobotEvent)
        return [e for e in evs if not names or e.event in names]

    def commands(self, robot: str) -> list[RobotCommand]:
        return self._on(self.keys.robot_cmd(robot), RobotCommand)

    def perception(self, robot: str) -> list[Perception]:
        return self._on(self.keys.robot_perception(robot), Perception)

    def interpreter(self) -> list[InterpreterState]:
        return [r.msg for r in self.records if isinstance(r.msg, InterpreterState)]

    def last_state_before_end(self, robot: str) -> RobotState | None:
        st = self.states(robot)
        return st[-1] if st else None


Result = tuple[bool, dict[str, Any], str]


def true_pose(st: RobotState) -> tuple[float, ...]:
    """The simulator's truth where the robot reports it (rovers), else its own pose."""
    return tuple(st.extra.get("true_pose", st.pose))


def wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def selected(ev: Evidence, robot: str) -> Result:
    sts = ev.interpreter()
    last = sts[-1].selected_robot if sts else ""
    return last == robot, {"selected_robot": last}, "" if last == robot else f"interpreter selected {last!r}"


def vj_drive(ev: Evidence, robot: str, min_distance_m: float = 0.3, force_scaled: bool = True) -> Result:
    """Driven by VJ: moved at least min_distance_m, and speed followed the force (eq. 1)."""
    sts, cmds = ev.states(robot), [c for c in ev.commands(robot) if c.ctype == "VJ" and c.name == "drive"]
    if len(sts) < 2 or not cmds:
        return False, {"vj_commands": len(cmds)}, "no VJ drive commands or no robot state"
    p0, p1 = true_pose(sts[0]), true_pose(sts[-1])
    dist = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
    speeds = [abs(c.args["linear"]) + abs(c.args["angular"]) for c in cmds]
    m = {"vj_commands": len(cmds), "distance_m": round(dist, 3), "speed_min": round(min(speeds), 3),
         "speed_max": round(max(speeds), 3)}
    if dist < min_distance_m:
        return False, m, f"moved {dist:.2f} m < {min_distance_m} m"
    if force_scaled and max(speeds) < 1.5 * min(speeds):
        return False, m, "speed did not follow the force"
    return True, m, ""


def guard_stop(ev: Evidence, robot: str, reason: str = "obstacle_front") -> Result:
    """Guarded teleoperation overrode the operator: a guard trip, and the IR clearance on that
    side (front face to the nearest thing it sees) stayed above zero throughout."""
    trips = [e for e in ev.events(robot, "guard_tripped") if e.data.get("reason") == reason]
    side = "ir_back_m" if reason.endswith("back") else "ir_front_m"
    clearances = [float(st.extra[side]) for st in ev.states(robot) if side in st.extra]
    m = {"guard_trips": len(trips), "min_clearance_m": round(min(clearances), 3) if clearances else None}
    if not trips:
        return False, m, f"no guard_tripped ({reason}) event"
    if not clearances:
        return False, m, f"no {side} in the robot's state"
    ok = min(clearances) > 0.0
    return ok, m, "" if ok else "clearance reached zero"


def goal(ev: Evidence, robot: str, tolerance_m: float = 0.3) -> Result:
    reached = ev.events(robot, "goal_reached")
    failed = ev.events(robot, "goal_failed")
    if not reached:
        why = failed[-1].detail if failed else "no goal_reached event"
        return False, {"goal_error_m": None}, why
    err = float(reached[-1].data.get("true_error_m", reached[-1].data.get("error_m", math.inf)))
    return err <= tolerance_m, {"goal_error_m": round(err, 3), "goal": reached[-1].data.get("goal")}, \
        "" if err <= tolerance_m else f"goal error {err:.2f} m > {tolerance_m} m"


def _states_between(ev: Evidence, robot: str, t_from: int, t_to: int) -> list[RobotState]:
    return [st for st in ev.states(robot) if t_from <= st.t_ns <= t_to]


def turn(ev: Evidence, robot: str, degrees: float, tolerance_deg: float = 3.0, procedure: str = "") -> Result:
    """A stored-procedure turn: the heading change from its procedure_started to its procedure_done."""
    started = [e for e in ev.events(robot, "procedure_started") if e.data.get("procedure") == procedure]
    if not started:
        return False, {}, f"no procedure_started for {procedure}"
    t0 = started[0].t_ns
    done = [e for e in ev.events(robot, "procedure_done") if e.data.get("procedure") == procedure and e.t_ns >= t0]
    if not done:
        return False, {}, f"no procedure_done for {procedure}"
    before = [st for st in ev.states(robot) if st.t_ns <= t0] or ev.states(robot)[:1]
    after = [st for st in ev.states(robot) if st.t_ns >= done[0].t_ns]
    if not before or not after:
        return False, {}, "no robot state around the turn"
    turned = wrap_deg(math.degrees(true_pose(after[0])[5] - true_pose(before[-1])[5]))
    err = abs(wrap_deg(turned - degrees))
    m = {"turned_deg": round(turned, 2), "turn_error_deg": round(err, 2)}
    return err <= tolerance_deg, m, "" if err <= tolerance_deg else f"turn error {err:.1f}° > {tolerance_deg}°"


def procedure(ev: Evidence, robot: str, name: str) -> Result:
    done = [e for e in ev.events(robot, "procedure_done") if e.data.get("procedure") == name]
    failed = [e for e in ev.events(robot, "procedure_failed") if e.data.get("procedure") == name]
    return bool(done), {"procedure": name}, "" if done else (failed[-1].detail if failed else f"{name} not done")


def scan(ev: Evidence, robot: str, objects: int = 3) -> Result:
    seen = ev.perception(robot)
    n = len(seen[-1].objects) if seen else 0
    return n >= objects, {"objects": n, "ids": [o["id"] for o in seen[-1].objects] if seen else []}, \
        "" if n >= objects else f"perceived {n} objects"


def pick(ev: Evidence, robot: str, min_lift_m: float = 0.05, object_id: str = "") -> Result:
    ok = [e for e in ev.events(robot, "grasp_result") if e.data.get("success")]
    # the pick command came with the pointing, which may be a step of its own just before
    cmds = [r.msg for r in ev.all if r.key == ev.keys.robot_cmd(robot) and isinstance(r.msg, RobotCommand)
            and r.msg.ctype == "PG" and r.msg.name == "pick" and r.msg.t_ns <= ev.t_to_ns]
    picked = cmds[-1].args["object_id"] if cmds else ""
    if not ok:
        failed = ev.events(robot, "procedure_failed", "grasp_result")
        return False, {"object": picked}, failed[-1].detail if failed else "no successful grasp_result"
    lift = float(ok[-1].data.get("lift_m", 0.0))
    m = {"object": picked, "lift_height_m": round(lift, 3), "grasp_force_n": ok[-1].data.get("grasp_force_n")}
    if object_id and picked != object_id:
        return False, m, f"picked {picked!r}, pointed at {object_id!r}"
    return lift >= min_lift_m, m, "" if lift >= min_lift_m else f"lifted {lift:.3f} m"


def put_down(ev: Evidence, robot: str, tolerance_m: float = 0.03) -> Result:
    placed = ev.events(robot, "placed")
    if not placed:
        return False, {}, "no placed event"
    err = float(placed[-1].data.get("error_m", math.inf))
    return err <= tolerance_m, {"place_error_m": round(err, 4)}, "" if err <= tolerance_m else f"{err:.3f} m off"


def gripper(ev: Evidence, robot: str, closure: float, tolerance: float = 0.15) -> Result:
    """The gripper reached the closure the MM gesture asked for."""
    got = [float(st.extra["gripper_closure"]) for st in ev.states(robot) if "gripper_closure" in st.extra]
    if not got:
        return False, {}, "no gripper state"
    best = min(got, key=lambda g: abs(g - closure))
    ok = abs(best - closure) <= tolerance
    return ok, {"gripper_closure": round(best, 3)}, "" if ok else f"gripper got to {best:.2f}, wanted {closure}"


def mm_move(ev: Evidence, robot: str, min_distance_m: float = 0.05) -> Result:
    sts = ev.states(robot)
    mm = [c for c in ev.commands(robot) if c.ctype == "MM" and c.name == "ee"]
    if len(sts) < 2 or not mm:
        return False, {"mm_commands": len(mm)}, "no MM ee commands"
    p0, p1 = sts[0].pose, sts[-1].pose
    d = math.dist(p0[:3], p1[:3])
    return d >= min_distance_m, {"mm_commands": len(mm), "ee_moved_m": round(d, 3)}, \
        "" if d >= min_distance_m else f"end effector moved {d:.3f} m"


def fingers(ev: Evidence, robot: str, closure: list[float], tolerance: float = 0.1) -> Result:
    """The hand reached the finger closures (f1 index, f2 middle, f3 thumb, f4-5) asked for."""
    sts = [st for st in ev.states(robot) if len(st.joints) >= 4]
    if not sts:
        return False, {}, "no hand state"
    def err(st) -> float:
        return max(abs(float(g) - w) for g, w in zip(st.joints[:4], closure))
    best = min(sts, key=err)
    got = [round(float(x), 3) for x in best.joints[:4]]
    ok = err(best) <= tolerance
    return ok, {"finger_closures": got}, "" if ok else f"fingers got to {got}, wanted {closure}"


def vj_turn(ev: Evidence, robot: str, min_deg: float = 15.0) -> Result:
    """A virtual-joystick turn in place: heading changed by at least min_deg (sign = direction)."""
    cmds = [c for c in ev.commands(robot) if c.ctype == "VJ" and c.name == "drive" and c.args["angular"] != 0]
    if not cmds:
        return False, {"vj_commands": 0}, "no VJ turn commands"
    # from the first turn command until the rover has come to rest after the last one
    sts = _states_between(ev, robot, cmds[0].t_ns, cmds[-1].t_ns + 500_000_000)
    if len(sts) < 2:
        return False, {"vj_commands": len(cmds)}, "no robot state during the turn"
    turned = wrap_deg(math.degrees(true_pose(sts[-1])[5] - true_pose(sts[0])[5]))
    ok = turned * math.copysign(1, min_deg) >= abs(min_deg)
    return ok, {"vj_commands": len(cmds), "turned_deg": round(turned, 1)}, "" if ok else f"turned {turned:.1f}°"


def pointed(ev: Evidence, robot: str, object_id: str) -> Result:
    """Point-to-goal chose the object the operator pointed at (eqs. 3-5)."""
    picks = [c.args["object_id"] for c in ev.commands(robot) if c.ctype == "PG" and c.name == "pick"]
    got = picks[-1] if picks else ""
    return got == object_id, {"object": got}, "" if got == object_id else f"chose {got or 'nothing'}"


def position(ev: Evidence, robot: str, x: list[float] | None = None, y: list[float] | None = None,
             z_min: float | None = None) -> Result:
    """The robot ended inside a box (true position): e.g. in the gap, or across it."""
    st = ev.last_state_before_end(robot)
    if st is None:
        return False, {}, "no robot state"
    p = true_pose(st)
    ok = (x is None or x[0] <= p[0] <= x[1]) and (y is None or y[0] <= p[1] <= y[1]) \
        and (z_min is None or p[2] >= z_min)
    return ok, {"position": [round(v, 3) for v in p[:3]]}, "" if ok else f"ended at {p[:3]}"


def fsm_pose(ev: Evidence, robot: str, position: list[float], rpy_deg: list[float],
             tolerance_m: float = 0.01, tolerance_deg: float = 3.0) -> Result:
    """Seed 002 FSM teleoperation: FSM deltas both moved and turned the tool frame, and it ended
    at the target pose (position within tolerance_m, orientation within tolerance_deg)."""
    deltas = [c for c in ev.commands(robot) if c.ctype == "FSM" and c.name == "delta"]
    moved = sum(math.hypot(*c.args["dp"]) for c in deltas)
    turned = sum(math.hypot(*c.args["drot"]) for c in deltas)
    st = ev.last_state_before_end(robot)
    if st is None or not deltas:
        return False, {"fsm_deltas": len(deltas)}, "no FSM delta commands or no arm state"
    pos_err = math.dist(st.pose[:3], position)
    got = orientation(st.pose[3:6])
    want = Rotation.from_euler("ZYX", [math.radians(a) for a in rpy_deg[::-1]])
    ang_err = math.degrees((want * got.inv()).magnitude())
    m = {"fsm_deltas": len(deltas), "commanded_path_m": round(moved, 4), "commanded_turn_deg": round(math.degrees(turned), 2),
         "position": [round(v, 4) for v in st.pose[:3]], "position_error_m": round(pos_err, 4),
         "orientation_error_deg": round(ang_err, 2)}
    if moved == 0.0 or turned == 0.0:
        return False, m, "the FSM did not both translate and rotate"
    ok = pos_err <= tolerance_m and ang_err <= tolerance_deg
    return ok, m, "" if ok else f"ended {pos_err * 100:.1f} cm and {ang_err:.1f}° from the target pose"


def heading_rezero(ev: Evidence, robot: str, correction_deg: list[float], bearing_deg: float,
                   tolerance_deg: float = 1.0) -> Result:
    """The interpreter re-zeroed the IMU heading on ``robot``: the bearing it computed from the
    robot's reported position is the one the operator pointed along (within tolerance_deg), and
    the drift it removed lies in ``correction_deg`` (what the sleeve's yaw drift amounts to by then)."""
    done = [s.last_command for s in ev.interpreter() if s.last_command.get("name") == "rezero_heading"]
    if not done:
        return False, {}, "no heading re-zero in the interpreter's state"
    r = done[-1]
    m = {k: r.get(k) for k in ("robot", "measured_yaw_deg", "expected_yaw_deg", "bias_deg", "correction_deg")}
    if r.get("robot") != robot:
        return False, m, f"re-zeroed on {r.get('robot')!r}, not {robot!r}"
    aim = abs(wrap_deg(float(r["expected_yaw_deg"]) - bearing_deg))
    if aim > tolerance_deg:
        return False, m, f"bearing to the robot {r['expected_yaw_deg']:.1f}° is {aim:.1f}° off {bearing_deg}°"
    ok = correction_deg[0] <= float(r["correction_deg"]) <= correction_deg[1]
    return ok, m, "" if ok else f"correction {r['correction_deg']:.1f}° outside {correction_deg}"


CHECKS: dict[str, Callable[..., Result]] = {
    f.__name__: f for f in (selected, vj_drive, guard_stop, goal, turn, procedure, scan, pick, put_down,
                            gripper, mm_move, fingers, position, vj_turn, pointed, fsm_pose,
                            heading_rezero)
}
