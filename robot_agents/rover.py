"""The ground rover's pure core (seed 000 §IV-B, §IV-C, §IV-D, §V, Table I).

A differential-drive rover (urdf/rover.urdf) in its own PyBullet world:

- VJ drive {linear, angular} under guarded teleoperation: the IR proximity rays
  and the ledge rays (rover_sensors.py) stop or refuse motion that would hit
  something or drive off an edge, with a ``guard_tripped`` event; the guard is on
  unless the command says ``guard: false`` (the command set's choice, per command).
  VJ stop stops. VJ is continuous: the deadman stops the rover 300 ms after the
  last one (base.py).
- SP turn_left_90 / turn_right_90 / u_turn {direction: left|right} closed loop
  on heading; straight {distance, speed} holding the heading and going around
  obstacles; dance; stop.
- PG goal {position, tolerance?, timeout_s?, speed?}: A* on an occupancy grid the
  rover builds from its own range rays, localised by odometry (optional drift);
  goal_accepted, goal_progress each second, goal_reached or goal_failed (reason).
- Peer rovers are mirrored as kinematic boxes from their published poses
  (``set_peer``), so rover A's world holds rover B where B stands, e.g. in the
  bridge gap for A to drive across.

The published pose is the odometry estimate (x, y, yaw) with the IMU's z, roll,
pitch; ``extra.true_pose`` is the simulator's truth, for tests and the demo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from protocol.capabilities import flag, number, string, vector
from protocol.messages import Perception, RobotCommand, RobotEvent

from .base import Rejected, RobotCore, command
from .params import RobotParams, param
from .rover_map import OccupancyGrid
from .rover_odometry import Odometry, wrap
from .rover_procedures import Dance, Navigate, Straight, Turn
from .rover_sensors import AXLE_HEIGHT, DECK_FRONT, DECK_HALF_WIDTH, DECK_REAR, RoverSensors
from .world import World

URDF = Path(__file__).parent / "urdf" / "rover.urdf"
WHEEL_RADIUS, TRACK = 0.06, 0.30
DECK_SIZE = (DECK_FRONT - DECK_REAR, 2 * DECK_HALF_WIDTH, 0.12)
DECK_OFFSET = ((DECK_FRONT + DECK_REAR) / 2, 0.0, 0.04)   # deck centre in the base frame
WHEEL_FORCE = 6.0            # N m per wheel motor
ACCEL, ALPHA = 2.0, 8.0      # speed-up limits (m/s^2, rad/s^2); stops are immediate
# Guard stopping distance d(v) = margin + v * t_react + v^2 / (2 a_brake).
GUARD_MARGIN, GUARD_REACT_S, GUARD_BRAKE = 0.05, 0.03, 2.0
MAP_EVERY = 6                # control steps between range-fan map updates while navigating
MAX_LINEAR, MAX_ANGULAR = 5.0, 10.0   # m/s, rad/s: what a VJ drive may ask (then clamped to the params)
GUARD_ARG = flag(required=False, doc="guarded teleoperation (default true)")


def stop_distance(v: float) -> float:
    v = abs(v)
    return GUARD_MARGIN + v * GUARD_REACT_S + v * v / (2 * GUARD_BRAKE)


def _parse_start(text: str) -> tuple[tuple, float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"--start {text!r}: expected X,Y,YAW_DEG or X,Y,Z,YAW_DEG") from None
    if len(vals) == 3:
        return (vals[0], vals[1], 0.0), vals[2]
    if len(vals) == 4:
        return tuple(vals[:3]), vals[3]
    raise ValueError(f"--start {text!r}: expected X,Y,YAW_DEG or X,Y,Z,YAW_DEG")


@dataclass(frozen=True)
class RoverParams(RobotParams):
    start: tuple | None = param(None, "start pose X,Y,YAW_DEG or X,Y,Z,YAW_DEG (default: the world's "
                                "start for this id)", parse=_parse_start, metavar="X,Y,YAW_DEG")
    max_linear: float = param(1.0, "m/s (VJ speeds above are clamped)", 0.0, 5.0, open_lo=True)
    max_angular: float = param(2.0, "rad/s", 0.0, 5.0, open_lo=True)
    odom_drift_scale: float = param(0.0, "odometry distance error (0.02 = 2%%)", 0.0, 1.0)
    odom_drift_heading: float = param(0.0, "odometry heading drift per metre driven", -90.0, 90.0,
                                      metavar="DEG_PER_M")


class RoverCore(RobotCore):
    kind = "rover"
    default_world = "field.yaml"
    Params = RoverParams
    # navigating (range fan, mapping, A*) is the rover's busiest mode
    bench_commands = (("PG", "goal", {"position": [6.0, -1.5, 0.0]}),)

    def __init__(self, rid: str, world: World | str | Path | None = None, params: RoverParams | None = None):
        super().__init__(rid, params)
        world = world if isinstance(world, World) else World.load(world or self.default_world)
        self.world, self.p = world, world.p
        prm = self.params
        start = prm.start
        if start is None:
            s = world.spec.start_for(rid)
            start = (s.position, s.yaw_deg)
        (sx, sy, sz), syaw = start
        yaw = math.radians(syaw)
        self.body = self.p.loadURDF(str(URDF), [sx, sy, sz + AXLE_HEIGHT + 0.002],
                                    self.p.getQuaternionFromEuler((0, 0, yaw)))
        joints = {self.p.getJointInfo(self.body, j)[1].decode(): j for j in range(self.p.getNumJoints(self.body))}
        self.wheels = [joints["wheel_left_joint"], joints["wheel_right_joint"]]
        # PyBullet reports the base's centre of mass; the base frame is offset from it
        self._com_offset = np.array(self.p.getDynamicsInfo(self.body, -1)[3])
        for w in self.wheels:
            self.p.changeDynamics(self.body, w, lateralFriction=1.0)
        self.max_linear, self.max_angular = prm.max_linear, prm.max_angular
        self.sensors = RoverSensors(world, self.body)
        self.odom = Odometry(sx, sy, yaw, WHEEL_RADIUS, TRACK, prm.odom_drift_scale, prm.odom_drift_heading)
        self.grid = self._make_grid(sx, sy)
        self.peers: dict[str, int] = {}
        self._init_control()
        self.true_pos, self.true_rpy = self._truth()
        self.reading = self.sensors.read(self.true_pos, self.true_rpy[2])
        self._drive(0.0, 0.0)

    def _init_control(self) -> None:
        """The control state every rover backend shares (PyBullet here, ROS 2 in rover_ros2.py)."""
        self.sim_t = 0.0
        self.vj = (0.0, 0.0)            # last VJ targets (linear, angular)
        self.vj_guard = True
        self.activity = None            # a procedure or goal (rover_procedures)
        self.cmd_v = self.cmd_w = 0.0   # rate-limited velocity actually sent to the wheels
        self.mode = "idle"
        self.guard = "ok"
        self.guard_blocking = False
        self.guard_trips = 0
        self._events: list[RobotEvent] = []

    def _make_grid(self, sx: float, sy: float) -> OccupancyGrid:
        xs, ys = [sx], [sy]
        for b in self.world.spec.statics:
            xs += [b.center[0] - b.size[0] / 2, b.center[0] + b.size[0] / 2]
            ys += [b.center[1] - b.size[1] / 2, b.center[1] + b.size[1] / 2]
        return OccupancyGrid((min(xs) - 3.0, min(ys) - 3.0), (max(xs) + 3.0, max(ys) + 3.0))

    # -- helpers --------------------------------------------------------------
    def queue(self, event: str, detail: str = "", /, **data: Any) -> None:
        self._events.append(self.event(event, detail, **data))

    def _flush(self) -> list[RobotEvent]:
        out, self._events = self._events, []
        return out

    def _truth(self):
        """The base frame's (axle midpoint's) true position and roll, pitch, yaw."""
        com, orn = self.p.getBasePositionAndOrientation(self.body)
        rot = np.array(self.p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        pos = tuple(float(v) for v in np.array(com) - rot @ self._com_offset)
        return pos, self.p.getEulerFromQuaternion(orn)

    def _drive(self, v: float, w: float) -> None:
        """Wheel velocity targets for body velocities (v m/s, w rad/s)."""
        left = (v - w * TRACK / 2) / WHEEL_RADIUS
        right = (v + w * TRACK / 2) / WHEEL_RADIUS
        self.p.setJointMotorControlArray(self.body, self.wheels, self.p.VELOCITY_CONTROL,
                                         targetVelocities=[left, right], forces=[WHEEL_FORCE] * 2)

    def _set_guard(self, state: str, **data: Any) -> None:
        if state == self.guard:
            return
        if state != "ok":
            self.guard_trips += 1
            self.queue("guard_tripped", state.replace("_", " "), reason=state, **data)
        elif self.guard != "off":
            self.queue("guard_cleared", f"guard clear (was {self.guard})", was=self.guard)
        self.guard = state

    def _stop_distance(self, v: float) -> float:
        return stop_distance(v)

    def _guarded(self, v: float, guarded: bool) -> float:
        """The linear speed the guard allows for a requested v (angular is never blocked)."""
        self.guard_blocking = False
        if not guarded:
            self.guard = "off"   # the command set switched it off for this command
            return v
        if v == 0.0:
            self._set_guard("ok")
            return v
        r = self.reading
        need = self._stop_distance(max(abs(v), abs(self.odom.v)))
        if v > 0 and (r.ledge_front or r.ir_front < need):
            reason = "ledge_front" if r.ledge_front else "obstacle_front"
            self._set_guard(reason, distance_m=round(r.ir_front, 3), speed=round(v, 3))
            self.guard_blocking = True
            return 0.0
        if v < 0 and (r.ledge_back or r.ir_back < need):
            reason = "ledge_back" if r.ledge_back else "obstacle_back"
            self._set_guard(reason, distance_m=round(r.ir_back, 3), speed=round(v, 3))
            self.guard_blocking = True
            return 0.0
        self._set_guard("ok")
        return v

    def _end_activity(self, status: str) -> None:
        a, self.activity = self.activity, None
        is_goal = isinstance(a, Navigate) and a.name == "goal"
        if status == "done":
            if is_goal:
                true_err = math.hypot(a.goal[0] - self.true_pos[0], a.goal[1] - self.true_pos[1])
                self.queue("goal_reached", f"within {a.remaining(self):.2f} m of the goal",
                           goal=list(a.goal), error_m=round(a.remaining(self), 3), true_error_m=round(true_err, 3))
            else:
                self.queue("procedure_done", a.name, procedure=a.name)
        else:
            reason = status.removeprefix("failed: ")
            self.queue("goal_failed" if is_goal else "procedure_failed", reason,
                       reason=reason, **({"goal": list(a.goal)} if is_goal else {"procedure": a.name}))
        self.mode = "idle"

    # -- RobotCore hooks ------------------------------------------------------
    def halt(self, reason: str) -> None:
        self.vj = (0.0, 0.0)
        self.cmd_v = self.cmd_w = 0.0
        self._drive(0.0, 0.0)
        if self.activity is not None:
            self._end_activity(f"failed: {reason}")
        self.mode = "estop" if reason == "estop" else "stopped"

    # -- commands: each @command declares a capability and handles it -------------------
    @command("VJ", "drive", continuous=True, args={
        "linear": number(-MAX_LINEAR, MAX_LINEAR, doc="m/s, clamped to --max-linear"),
        "angular": number(-MAX_ANGULAR, MAX_ANGULAR, doc="rad/s, clamped to --max-angular"),
        "guard": GUARD_ARG}, doc="guarded teleoperation (seed 000 §IV-C)")
    def _vj_drive(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        guard = cmd.args.get("guard", True)
        self._take_over("failed: overridden by VJ")
        lin = max(-self.max_linear, min(self.max_linear, cmd.args["linear"]))
        ang = max(-self.max_angular, min(self.max_angular, cmd.args["angular"]))
        self.vj, self.vj_guard, self.mode = (lin, ang), guard, "vj"
        # refuse at once, in the callback, what the latest readings say is unsafe
        if self._guarded(lin, guard) == 0.0 and lin != 0.0:
            self.cmd_v = 0.0
            self._drive(0.0, self.cmd_w)
        return self._flush()

    @command("VJ", "stop", args={"guard": GUARD_ARG}, doc="end of a VJ stream: stop")
    def _vj_stop(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        self._take_over("failed: overridden by VJ")
        self.halt("vj stop")
        return self._flush()

    def _take_over(self, why: str) -> None:
        if self.activity is not None:
            self._end_activity(why)
        self.vj = (0.0, 0.0)

    def _begin(self, act) -> list[RobotEvent]:
        self.activity, self.mode = act, f"sp:{act.name}"
        self.queue("procedure_started", act.name, procedure=act.name)
        return self._flush()

    @command("SP", "stop", doc="stop the running procedure or goal")
    def _sp_stop(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        self._take_over("failed: replaced by SP stop")
        self.halt("stop")
        self.queue("procedure_done", "stop", procedure="stop")
        return self._flush()

    @command("SP", "turn_left_90", doc="turn 90 degrees left on the spot, closed loop on heading")
    @command("SP", "turn_right_90", doc="turn 90 degrees right on the spot")
    def _sp_turn(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        self._take_over(f"failed: replaced by SP {cmd.name}")
        turn = math.pi / 2 if cmd.name == "turn_left_90" else -math.pi / 2
        return self._begin(Turn(cmd.name, self.odom.yaw, turn))

    @command("SP", "u_turn", args={"direction": string("left", "right", required=False,
                                                       doc="default left")})
    def _sp_u_turn(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        self._take_over(f"failed: replaced by SP {cmd.name}")
        left = cmd.args.get("direction", "left") == "left"
        yaw = self.odom.yaw
        act = Turn(cmd.name, yaw, math.pi if left else -math.pi)
        act.target = wrap(yaw + (math.pi - 1e-6 if left else -math.pi + 1e-6))
        return self._begin(act)

    @command("SP", "straight", args={"distance": number(0.05, 100.0, required=False, doc="m, default 2"),
                                     "speed": number(0.05, MAX_LINEAR, required=False,
                                                     doc="m/s, default 0.3, at most --max-linear")},
             doc="drive straight holding the heading, around obstacles")
    def _sp_straight(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        speed = cmd.args.get("speed", 0.3)
        if speed > self.max_linear:
            raise Rejected(f"args.speed: {speed} is above this rover's --max-linear {self.max_linear}")
        self._take_over(f"failed: replaced by SP {cmd.name}")
        return self._begin(Straight(cmd.name, self, cmd.args.get("distance", 2.0), speed))

    @command("SP", "dance")
    def _sp_dance(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        self._take_over(f"failed: replaced by SP {cmd.name}")
        return self._begin(Dance(cmd.name, self.sim_t, self.odom.yaw))

    @command("PG", "goal", args={
        "position": vector(3, -1000.0, 1000.0, doc="goal in the world frame, m (z ignored)"),
        "tolerance": number(0.02, 5.0, required=False, doc="m, default 0.15"),
        "timeout_s": number(1.0, 3600.0, required=False, doc="default 90"),
        "speed": number(0.05, MAX_LINEAR, required=False, doc="m/s, default 0.4")},
        doc="navigate there: A* on the rover's own occupancy grid (seed 000 §IV-D)")
    def _pg_goal(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        tol = cmd.args.get("tolerance", 0.15)
        timeout = cmd.args.get("timeout_s", 90.0)
        speed = cmd.args.get("speed", 0.4)
        if speed > self.max_linear:
            raise Rejected(f"args.speed: {speed} is above this rover's --max-linear {self.max_linear}")
        goal = cmd.args["position"][:2]
        if not self.grid.inside(self.grid.index(goal)):
            raise Rejected(f"args.position: goal {list(goal)} is outside the rover's map")
        if self.activity is not None:
            self._end_activity("failed: replaced by a new goal")
        self.vj = (0.0, 0.0)
        self.activity, self.mode = Navigate("goal", self, goal, tol, timeout, speed), "pg"
        self.queue("goal_accepted", f"goal {goal[0]:.2f}, {goal[1]:.2f}", goal=list(goal),
                   distance_m=round(self.activity.remaining(self), 3))
        return self._flush()

    def _sense(self, now_ns: int) -> None:
        """Pose, odometry and the guard's sensor reading for this step."""
        self.true_pos, self.true_rpy = self._truth()
        js = self.p.getJointStates(self.body, self.wheels)
        self.odom.update(js[0][1], js[1][1], self.true_rpy[2], self.dt)
        self.reading = self.sensors.read(self.true_pos, self.true_rpy[2])

    def _advance(self) -> None:
        self.p.stepSimulation()

    def physics_step(self, now_ns: int) -> list[RobotEvent]:
        self._sense(now_ns)
        if self.activity is not None and self.steps % MAP_EVERY == 0:
            self._map()
        if self.activity is not None:
            v, w, status = self.activity.step(self)
            guarded = True
        else:
            (v, w), status, guarded = self.vj, None, self.vj_guard
        v = self._guarded(v, guarded)
        if status is not None:
            self._end_activity(status)
            v = w = 0.0
        self._ramp(v, w)
        self._advance()
        self.sim_t += self.dt
        return self._flush()

    def _ramp(self, v: float, w: float) -> None:
        """Limit speed-ups; slowing down and stopping are immediate."""
        def toward(cur: float, want: float, rate: float) -> float:
            if abs(want) <= abs(cur) or cur * want < 0:
                return want if cur * want >= 0 else 0.0
            return cur + max(-rate * self.dt, min(rate * self.dt, want - cur))
        self.cmd_v = toward(self.cmd_v, v, ACCEL)
        self.cmd_w = toward(self.cmd_w, w, ALPHA)
        self._drive(self.cmd_v, self.cmd_w)

    def _map(self) -> None:
        """Range fan and ledge drops into the grid, placed by odometry (what the rover knows)."""
        origins, ends, hits, _ = self.sensors.fan(self.true_pos, self.true_rpy[2])
        to_odom = self._truth_to_odom()
        self.grid.add_rays(to_odom(origins), to_odom(ends), hits)
        if self.reading.ledge_points:
            self.grid.add_obstacles(to_odom(np.asarray(self.reading.ledge_points)))

    def _truth_to_odom(self):
        dyaw = self.odom.yaw - self.true_rpy[2]
        c, s = math.cos(dyaw), math.sin(dyaw)
        t = np.array(self.true_pos[:2])
        o = np.array([self.odom.x, self.odom.y])
        rot = np.array([[c, -s], [s, c]])
        return lambda pts: (np.asarray(pts) - t) @ rot.T + o

    def state_fields(self) -> dict[str, Any]:
        pos, rpy = self.true_pos, self.true_rpy
        return {
            "mode": self.mode,
            "pose": (self.odom.x, self.odom.y, pos[2], rpy[0], rpy[1], self.odom.yaw),
            "velocity": (self.odom.v, self.odom.w),
            "guard": self.guard,
            "extra": {
                "true_pose": [round(float(v), 4) for v in (*pos, *rpy)],
                "odom_error_m": round(math.hypot(pos[0] - self.odom.x, pos[1] - self.odom.y), 4),
                "ir_front_m": round(self.reading.ir_front, 3),
                "ir_back_m": round(self.reading.ir_back, 3),
                "ledge_front": self.reading.ledge_front,
                "ledge_back": self.reading.ledge_back,
                "activity": getattr(self.activity, "name", ""),
                "peers": sorted(self.peers),
            },
        }

    def status_fields(self) -> dict[str, Any]:
        return {"guard_trips": self.guard_trips, "vj": list(self.vj), "vj_guard": self.vj_guard,
                "activity": getattr(self.activity, "name", ""), "peers": sorted(self.peers),
                "odom_distance_m": round(self.odom.distance, 3)}

    # -- peers and perception ---------------------------------------------------
    mirrors_peers = True

    def set_peer(self, peer_id: str, kind: str, pose: tuple) -> None:
        """Mirror another rover's deck as a kinematic box at its published pose."""
        if kind != "rover":
            return
        if peer_id not in self.peers:
            self.peers[peer_id] = self.world.add_kinematic_box(f"peer:{peer_id}", DECK_SIZE)
        x, y, z, roll, pitch, yaw = pose
        orn = self.p.getQuaternionFromEuler((roll, pitch, yaw))
        rot = np.array(self.p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        centre = np.array([x, y, z]) + rot @ np.array(DECK_OFFSET)
        self.p.resetBasePositionAndOrientation(self.peers[peer_id], centre.tolist(), orn)

    def drop_peer(self, peer_id: str) -> None:
        body = self.peers.pop(peer_id, None)
        if body is not None:
            self.p.removeBody(body)
            self.world.names.pop(body, None)
            self.world.body.pop(f"peer:{peer_id}", None)

    def perception(self, now_ns: int) -> Perception:
        """What the range fan sees now: one object per body hit, at the mean hit point."""
        _, ends, hits, bodies = self.sensors.fan(self.true_pos, self.true_rpy[2])
        to_odom = self._truth_to_odom()
        seen: dict[int, list] = {}
        for end, hit, b in zip(ends, hits, bodies):
            if hit:
                seen.setdefault(b, []).append(end)
        objects = []
        for b, pts in seen.items():
            name = self.world.names.get(b, f"body{b}")
            lo, hi = self.p.getAABB(b)
            mean = to_odom(np.mean(pts, axis=0)[None, :])[0]
            objects.append({"id": name, "cls": "rover" if name.startswith("peer:") else self._role(name),
                            "position": (float(mean[0]), float(mean[1]), float((lo[2] + hi[2]) / 2)),
                            "size": tuple(float(h - l) for l, h in zip(lo, hi))})
        return Perception(t_ns=now_ns, frame="world", objects=tuple(objects))

    def _role(self, name: str) -> str:
        for b in self.world.spec.statics:
            if b.id == name:
                return "obstacle" if b.role == "box" else b.role
        return "object"
