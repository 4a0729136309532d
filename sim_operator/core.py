"""The simulated operator's pure core: what a person at a screen sees, and the gesture they make next.

``step(msg, origin)`` takes what the screen shows (robot states, perceived objects, robot events,
and the interpreter's state: seed 002 §2.3.3's display of the FSM's mode);
``act(t_ns)`` returns the operator's intent at that time: the gesture formed and both arm links'
angles (an ``ImuSample``). Only message timestamps are read, so a trial repeats exactly.

A person sees late and imprecisely: every observation reaches the plan ``perception_delay_s``
after its stamp, displaced by noise that is larger along the camera's line of sight than across
it. They act after a reaction time, hold a gesture for a while, rest between two gestures, and
move the hand in smooth steps toward what they want, looking again after each. When they see
that something went wrong (the grasp missed, the object moved, the placement is off) they go
back and do it again, which counts as another attempt.

Plans are generators, one per control scheme (``PLANS``): each yields until the next tick.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from protocol import fsm_state
from protocol.frames import direction, orientation
from protocol.fsm_state import COARSE, FINE, IDLE, MOTIONS, TRANSLATION, FsmState
from protocol.messages import ImuSample, InterpreterState, Message, Perception, RobotEvent, RobotState

from .population import OperatorParams

REST_ARM = ((0.0, 0.0, 0.0), (0.0, -90.0, 0.0))   # forearm forward, upper arm hanging
LINK_M = 0.3                                     # the person's own forearm and upper arm
REACH_M = 0.16                                   # hand moves this far before re-clutching
MAX_ATTEMPTS = 3
RETREAT_M = 0.06        # how far the gripper backs off upward after letting go
GRIP_SEEN = 0.3         # gripper closure above which the fingers are seen closed (or on an object)
RESTING_M = 0.012       # an object seen this close to its resting height lies on the table
PUSHED_M = 0.012        # an object seen this far from where it lay is being pushed
MAX_PRESSES = 4         # a gesture the robot did not react to is made again, up to this often
NOTICE_S = 1.0          # how long after releasing a gesture a person expects the robot to react


@dataclass(frozen=True)
class Scheme:
    """What the operator knows of the control scheme: a role -> the gesture that does it."""
    gestures: dict[str, str]
    shoulder: tuple[float, float, float]       # where the operator stands in the robot's world
    camera: tuple[float, float, float]         # the screen's viewpoint
    rest: str = "rest"


@dataclass(frozen=True)
class Task:
    name: str
    robot: str = ""                             # the robot the operator watches
    target: str = ""                            # the object to move
    spot: tuple[float, float] = (0.0, 0.0)      # the marked spot
    table_top: float = 0.0
    path: tuple[tuple[float, float], ...] = ()  # waypoints to traverse
    goal: tuple[float, ...] = ()                # x, y, z, rotation vector (rad) of the tool at B
    R_CB: tuple = ()                            # the screen's axes in the robot's base frame (columns)
    method: str = ""                            # seed 002 §3.3 method the operator drives
    frames: tuple[str, str] = ("C", "C")        # its translation and rotation frames: C, B or T
    fsm_states: bool = False                    # the method has seed 002's FSM (Idle, coarse / fine)
    grasp: str = "top"                          # how the end effector takes the object (GRASPS)


@dataclass
class Intent:
    gesture: str
    forearm: tuple[float, float, float]
    upper_arm: tuple[float, float, float]


@dataclass
class Log:
    attempts: int = 1
    corrections: list[str] = field(default_factory=list)
    done: bool = False
    done_t_ns: int = 0


class Eye:
    """Delayed, noisy view through the camera: observations become visible after the delay."""

    def __init__(self, p: OperatorParams, camera, rng: np.random.Generator):
        self.p, self.camera, self.rng = p, np.asarray(camera, float), rng
        self.seen: dict[str, list[tuple[int, np.ndarray]]] = {}

    def noise(self, pos: np.ndarray) -> np.ndarray:
        los = pos - self.camera
        los = los / (np.linalg.norm(los) or 1.0)
        n = self.rng.normal(0.0, self.p.lateral_noise_m, 3)
        along = float(n @ los)
        return n - along * los + los * self.rng.normal(0.0, self.p.depth_noise_m)

    def observe(self, key: str, t_ns: int, pos) -> None:
        pos = np.asarray(pos, float)
        q = self.seen.setdefault(key, [])
        q.append((t_ns, pos + self.noise(pos)))
        del q[:-64]

    def look(self, key: str, now_ns: int) -> np.ndarray | None:
        """The newest observation old enough to have reached the operator."""
        due = now_ns - int(self.p.perception_delay_s * 1e9)
        for t, pos in reversed(self.seen.get(key, ())):
            if t <= due:
                return pos
        return None


def arm_angles(hand: np.ndarray) -> tuple[tuple, tuple]:
    """Two-link inverse kinematics of the person's arm: the elbow hangs below the shoulder-hand
    line. Returns (forearm, upper_arm) roll, pitch, yaw in degrees (the IMU's convention)."""
    d = float(np.linalg.norm(hand))
    d = min(max(d, 1e-6), 2 * LINK_M * 0.999)
    h = hand / np.linalg.norm(hand) * d
    axis = h / d
    down = np.array([0.0, 0.0, -1.0])
    n = down - (down @ axis) * axis
    n = n / (np.linalg.norm(n) or 1.0)
    elbow = h / 2 + math.sqrt(LINK_M ** 2 - (d / 2) ** 2) * n
    return _rpy((h - elbow) / LINK_M), _rpy(elbow / LINK_M)


def _rpy(u: np.ndarray) -> tuple[float, float, float]:
    return (0.0, math.degrees(math.asin(max(-1.0, min(1.0, float(u[2]))))), math.degrees(math.atan2(u[1], u[0])))


def rest_hand() -> np.ndarray:
    return LINK_M * (direction(-90.0, 0.0) + direction(0.0, 0.0))


def aim(origin, target) -> tuple[float, float, float]:
    d = np.asarray(target, float) - np.asarray(origin, float)
    return _rpy(d / np.linalg.norm(d))


Plan = Generator[Intent, None, None]


class Operator:
    def __init__(self, params: OperatorParams, scheme: Scheme, task: Task, plan: str, seed: int = 0):
        self.p, self.scheme, self.task = params, scheme, task
        self.rng = np.random.default_rng(seed)
        self.eye = Eye(params, scheme.camera, self.rng)
        self.now_ns = 0
        self.t0_ns: int | None = None
        self.events: list[tuple[int, RobotEvent]] = []
        self.extra: list[tuple[int, dict]] = []
        self.shown: list[tuple[int, FsmState | None]] = []   # the FSM's state as the screen showed it
        self.fsm_set_to: tuple[str, str] | None = None        # the (motion, control) mode it last set
        self.log = Log()
        self.intent = Intent(scheme.rest, *REST_ARM)
        self.hand = rest_hand()
        self._plan = PLANS[plan](self)

    # -- what the screen shows -------------------------------------------------
    def step(self, msg: Message, origin: str = "") -> None:
        if isinstance(msg, RobotState):
            self.eye.observe(f"robot:{origin}", msg.t_ns, msg.pose[:3])
            self.eye.observe(f"heading:{origin}", msg.t_ns, (math.cos(msg.pose[5]), math.sin(msg.pose[5]), 0.0))
            self.eye.observe(f"rpy:{origin}", msg.t_ns, msg.pose[3:6])
            self.extra.append((msg.t_ns, dict(msg.extra)))
            del self.extra[:-64]
        elif isinstance(msg, Perception):
            for o in msg.objects:
                self.eye.observe(f"object:{o['id']}", msg.t_ns, o["position"])
                self.eye.observe(f"size:{o['id']}", msg.t_ns, o["size"])
        elif isinstance(msg, RobotEvent):
            self.events.append((msg.t_ns, msg))
        elif isinstance(msg, InterpreterState):
            self.shown.append((msg.t_ns, fsm_state.parse(msg.fsm_state)))
            del self.shown[:-64]

    def event_seen(self, names: tuple[str, ...], since_ns: int, procedure: str = "") -> RobotEvent | None:
        """The first event of those names seen since then; with ``procedure``, only that procedure's
        (a misread gesture may start another one: its end is not the answer awaited)."""
        due = self.now_ns - int(self.p.perception_delay_s * 1e9)
        for t, e in self.events:
            if since_ns <= t <= due and e.event in names and (
                    not procedure or e.data.get("procedure", e.data.get("name", procedure)) == procedure):
                return e
        return None

    def _newest(self, seen: list[tuple[int, object]], default):
        """The newest of ``seen`` (stamped, oldest first) old enough to have reached the operator."""
        due = self.now_ns - int(self.p.perception_delay_s * 1e9)
        for t, x in reversed(seen):
            if t <= due:
                return x
        return default

    def state_seen(self) -> dict:
        return self._newest(self.extra, {})

    def fsm_seen(self) -> FsmState | None:
        """The FSM's state on the screen (None: none shown yet)."""
        return self._newest(self.shown, None)

    # -- what the operator does --------------------------------------------------
    def act(self, t_ns: int) -> tuple[Intent, ImuSample]:
        self.now_ns = t_ns
        if self.t0_ns is None:
            self.t0_ns = t_ns
        if not self.log.done:
            try:
                self.intent = next(self._plan)
            except StopIteration:
                self.log.done, self.log.done_t_ns = True, t_ns
                self.intent = Intent(self.scheme.rest, *REST_ARM)
        i = self.intent
        return i, ImuSample(t_ns=t_ns, forearm=i.forearm, upper_arm=i.upper_arm)

    @property
    def elapsed_s(self) -> float:
        return (self.now_ns - (self.t0_ns or self.now_ns)) / 1e9

    # -- building blocks of a plan (each a generator yielding once a tick) -------
    def hold(self, gesture: str, seconds: float, forearm=None, upper_arm=None) -> Plan:
        fa, ua = forearm or REST_ARM[0], upper_arm or REST_ARM[1]
        end = self.now_ns + int(seconds * 1e9)
        while self.now_ns < end:
            yield Intent(gesture, fa, ua)

    def rest(self, seconds: float, **arm) -> Plan:
        yield from self.hold(self.scheme.rest, seconds, **arm)

    def press(self, role: str, **arm) -> Plan:
        """React, form the gesture, hold it, release."""
        yield from self.rest(self.p.reaction_s, **arm)
        yield from self.hold(self.scheme.gestures[role], self.p.hold_s, **arm)
        yield from self.rest(self.p.transition_s, **arm)

    def press_until(self, role: str, reacted: Callable[[], bool], **arm) -> Generator[Intent, None, bool]:
        """Press, and look for the robot's reaction; a person who sees none (the sleeve missed or
        misread the gesture) makes it again. True once it reacted."""
        for _ in range(MAX_PRESSES):
            yield from self.press(role, **arm)
            end = self.now_ns + int(NOTICE_S * 1e9)
            while self.now_ns < end:
                if reacted():
                    return True
                yield Intent(self.scheme.rest, *self._rest_arm(arm))
            self.log.corrections.append(f"t={self.elapsed_s:.1f}s: {role} ({self.scheme.gestures[role]}) "
                                        "did nothing; again")
        return False

    def start(self, role: str, procedure: str, **arm) -> Generator[Intent, None, bool]:
        """Press for a procedure until the robot reports it started (or refused it)."""
        since = self.now_ns
        return (yield from self.press_until(role, lambda: self.event_seen(
            ("procedure_started", "procedure_failed", "cmd_rejected"), since, procedure) is not None, **arm))

    @staticmethod
    def _rest_arm(arm: dict) -> tuple:
        return arm.get("forearm") or REST_ARM[0], arm.get("upper_arm") or REST_ARM[1]

    def wait_for(self, names: tuple[str, ...], since_ns: int, timeout_s: float,
                 procedure: str = "") -> Generator[Intent, None, RobotEvent | None]:
        end = self.now_ns + int(timeout_s * 1e9)
        while self.now_ns < end:
            e = self.event_seen(names, since_ns, procedure)
            if e is not None:
                return e
            yield Intent(self.scheme.rest, *REST_ARM)
        return None

    def look(self, key: str) -> np.ndarray | None:
        return self.eye.look(key, self.now_ns)

    def servo(self, role: str, goal: Callable[[], np.ndarray | None], follow: str,
              timeout_s: float = 20.0, abort: Callable[[], bool] = lambda: False) -> Generator[Intent, None, bool]:
        """Hold the mimicry gesture and move the hand to bring ``follow`` (what the operator
        watches) to ``goal``: look, step the hand by a share of the error, look again after a
        reaction time; re-clutch (release, bring the hand back, form it again) at the reach.
        ``abort``: what makes the operator stop and let go (it sees something go wrong)."""
        gesture = self.scheme.gestures[role]
        end = self.now_ns + int(timeout_s * 1e9)
        self.hand = rest_hand()
        yield from self.rest(self.p.transition_s, **self._arm())
        settled, engaged = 0, False
        while self.now_ns < end:
            g, seen = goal(), self.look(follow)
            if abort():
                break
            if g is None or seen is None:
                yield Intent(gesture if engaged else self.scheme.rest, *self._arm().values())
                continue
            err = g - seen
            if np.linalg.norm(err) < self.p.tolerance_m:
                settled += 1
                if settled >= 2:
                    yield from self.relax()
                    return True
            else:
                settled = 0
            step = np.clip(self.p.servo_gain * err, -0.05, 0.05)
            if np.linalg.norm(self.hand + step - rest_hand()) > REACH_M:   # re-clutch
                yield from self.relax()
                yield from self.rest(self.p.transition_s, **self._arm())
                engaged = False
                continue
            if not engaged:   # form the gesture first, hand still: the sleeve reads it a moment later
                yield from self.hold(gesture, self.p.settle_s, **self._arm())
                engaged = True
            yield from self.reach(self.hand + step, gesture)   # then the eye checks again
        yield from self.relax()
        return False

    def reach(self, to: np.ndarray, gesture: str) -> Plan:
        """Move the hand to ``to`` along a smooth (minimum-jerk-like) profile in a reaction time."""
        start, t_start = self.hand.copy(), self.now_ns
        move_end = t_start + int(self.p.reaction_s * 1e9)
        while self.now_ns < move_end:
            f = min(1.0, (self.now_ns - t_start) / max(move_end - t_start, 1))
            self.hand = start + (to - start) * (3 * f * f - 2 * f ** 3)
            yield Intent(gesture, *self._arm().values())
        self.hand = np.asarray(to, float)

    def relax(self) -> Plan:
        """End a mimicry stretch as a person does: let go of the gesture with the arm still, then
        bring the hand back to rest (moving it while the gesture is still read would drag the
        robot back with it)."""
        yield from self.rest(self.p.settle_s, **self._arm())
        yield from self.reach(rest_hand(), self.scheme.rest)

    def _arm(self) -> dict:
        fa, ua = arm_angles(self.hand)
        return {"forearm": fa, "upper_arm": ua}


# -- plans ---------------------------------------------------------------------------
def _size(op: Operator) -> np.ndarray:
    s = op.look(f"size:{op.task.target}")
    return s if s is not None else np.array([0.04, 0.04, 0.04])


def carry_and_place(op: Operator) -> Generator[Intent, None, bool]:
    """Move the held object over the marked spot, lower it, let go; True when it lies there."""
    t = op.task
    obj = f"object:{t.target}"
    half = lambda: float(_size(op)[2]) / 2  # noqa: E731
    over = lambda: np.array([*t.spot, t.table_top + half() + 0.05])  # noqa: E731
    yield from op.servo("move", over, obj)
    low = lambda: np.array([*t.spot, t.table_top + half() + 0.006])  # noqa: E731
    yield from op.servo("move", low, obj)
    yield from op.press_until("open", lambda: gripper_open(op))   # a missed open leaves it closed
    ee = op.look(f"robot:{t.robot}")
    if ee is not None:                      # back off upward, clear of the object, before anything else
        yield from op.servo("move", lambda: ee + (0, 0, RETREAT_M), f"robot:{t.robot}", timeout_s=4.0)
    return placed(op)


def placed(op: Operator) -> bool:
    """The object lies on the spot: there in the plane, down on the table, the fingers apart."""
    t = op.task
    seen = op.look(f"object:{t.target}")
    return (seen is not None and float(np.linalg.norm(seen[:2] - np.asarray(t.spot))) < 3 * op.p.tolerance_m
            and abs(float(seen[2]) - (t.table_top + float(_size(op)[2]) / 2)) < RESTING_M and gripper_open(op))


def open_first(op: Operator, role: str) -> Plan:
    """The screen shows the gripper (or hand) closed where it should be open (a misread gesture
    closed it): open it (``role``, a toggle) before going on."""
    if not gripper_open(op):
        op.log.corrections.append(f"t={op.elapsed_s:.1f}s: the gripper is closed; open it first")
        yield from op.press_until(role, lambda: gripper_open(op))


def gripper_open(op: Operator) -> bool:
    """What the screen shows of the fingers: apart (a grip by hand holds nothing the arm knows of,
    so the operator reads the fingers, not the arm's 'held')."""
    st = op.state_seen()
    return not st.get("held") and st.get("gripper_closure", 0.0) < GRIP_SEEN


def gripper_closed(op: Operator) -> bool:
    """The fingers closed, or closing on an object (it stops them about half closed)."""
    st = op.state_seen()
    return bool(st.get("held")) or st.get("gripper_closure", 0.0) > GRIP_SEEN


def lifted(op: Operator, z0: float) -> bool:
    seen = op.look(f"object:{op.task.target}")
    return seen is not None and seen[2] - z0 > 0.03


def mm_pick_place(op: Operator) -> Plan:
    """Seed 000 §IV-A / seed 004: mimic the end effector down to the object, close, carry, open."""
    t = op.task
    obj = f"object:{t.target}"
    while op.look(obj) is None:
        yield Intent(op.scheme.rest, *REST_ARM)
    while True:
        z0 = float(op.look(obj)[2])
        hover = lambda: op.look(obj) + (0, 0, 0.10)  # noqa: E731
        yield from op.servo("move", hover, f"robot:{t.robot}")
        yield from open_first(op, "open")   # a misread fist closed it: open before going down
        at = op.look(obj).copy()      # straight down from over it; a cube that moves is being pushed
        top = at + (0, 0, max(-0.005, float(_size(op)[2]) / 2 - 0.025))
        pushed = lambda at=at: float(np.linalg.norm(op.look(obj)[:2] - at[:2])) > PUSHED_M  # noqa: E731
        for _ in range(MAX_PRESSES):     # a gripper seen closing on the way down: stop, open it, go on
            down = yield from op.servo("move", lambda top=top: top, f"robot:{t.robot}",
                                       abort=lambda pushed=pushed: pushed() or not gripper_open(op))
            if down or pushed():
                break
            op.log.corrections.append(f"t={op.elapsed_s:.1f}s: the gripper closed on the way down; open it")
            yield from op.press_until("open", lambda: gripper_open(op))
        if not down:
            op.log.corrections.append(f"t={op.elapsed_s:.1f}s: pushing the cube; up and over it again")
            yield from op.servo("move", lambda: op.look(f"robot:{t.robot}") + (0, 0, 0.06), f"robot:{t.robot}",
                                timeout_s=4.0)
            continue
        yield from op.press_until("close", lambda: gripper_closed(op))
        up = lambda z0=z0: np.array([*op.look(obj)[:2], z0 + 0.10])  # noqa: E731
        yield from op.servo("move", up, obj, timeout_s=6.0)
        if lifted(op, z0) and (yield from carry_and_place(op)):
            return
        if op.log.attempts >= MAX_ATTEMPTS:
            return
        op.log.attempts += 1
        op.log.corrections.append(f"t={op.elapsed_s:.1f}s: not lifted or not on the spot; again")
        yield from op.press_until("open", lambda: gripper_open(op))
        yield from op.servo("move", lambda: op.look(f"robot:{t.robot}") + (0, 0, 0.08), f"robot:{t.robot}", timeout_s=4.0)


def pg_pick_place(op: Operator) -> Plan:
    """Seed 000 §IV-D: scan, point at the object, "pick that up"; then carry it by mimicry."""
    t = op.task
    obj = f"object:{t.target}"
    while True:
        since = op.now_ns
        yield from op.start("scan", "scan")
        yield from op.wait_for(("procedure_done",), since, 15.0, "scan")
        while op.look(obj) is None:
            yield Intent(op.scheme.rest, *REST_ARM)
        z0 = float(op.look(obj)[2])
        noise = op.rng.normal(0.0, op.p.pointing_noise_deg, 2)
        fa = aim(op.scheme.shoulder, op.look(obj))
        fa = (0.0, fa[1] + noise[0], fa[2] + noise[1])
        since = op.now_ns
        yield from op.start("pick", "pick", forearm=fa)
        e = yield from op.wait_for(("procedure_done", "procedure_failed", "cmd_rejected"), since, 40.0, "pick")
        if e is not None and e.event == "procedure_done" and lifted(op, z0) and (yield from carry_and_place(op)):
            return
        if op.log.attempts >= MAX_ATTEMPTS:
            return
        op.log.attempts += 1
        op.log.corrections.append(f"t={op.elapsed_s:.1f}s: {e.event if e else 'no answer'}; point again")
        if not gripper_open(op):
            yield from op.press_until("open", lambda: gripper_open(op))


def drive_path(op: Operator) -> Plan:
    """Seed 003: follow the marked path by turning toward the next waypoint and driving on;
    the operator stops to turn again when it sees the heading drift off (its correction)."""
    t = op.task
    rover, heading = f"robot:{t.robot}", f"heading:{t.robot}"
    gestures = op.scheme.gestures
    i = 1
    while i < len(t.path):
        pos, h = op.look(rover), op.look(heading)
        if pos is None or h is None:
            yield Intent(op.scheme.rest, *REST_ARM)
            continue
        goal = np.asarray(t.path[i])
        to = goal - pos[:2]
        if np.linalg.norm(to) < WAYPOINT_M:
            i += 1
            continue
        err = _wrap(math.atan2(to[1], to[0]) - math.atan2(h[1], h[0]))
        if abs(err) > TURN_START_RAD:
            yield from op.rest(op.p.reaction_s)
            g = gestures["left"] if err > 0 else gestures["right"]
            while True:
                pos, h = op.look(rover), op.look(heading)
                to = goal - pos[:2]
                e = _wrap(math.atan2(to[1], to[0]) - math.atan2(h[1], h[0]))
                if abs(e) < TURN_STOP_RAD or e * err < 0:
                    break
                yield Intent(g, *REST_ARM)
            yield from op.rest(op.p.transition_s)
            continue
        yield Intent(gestures["forward"], *REST_ARM)


def point_to_goal(op: Operator) -> Plan:
    """Seed 000 §IV-D on the field: point at the goal on the ground and hold the PG gesture; the
    rover plans and drives itself. If it stops further than the operator accepts, point again."""
    t = op.task
    goal = np.array([*t.path[-1], 0.0])
    while True:
        noise = op.rng.normal(0.0, op.p.pointing_noise_deg, 2)
        fa = aim(op.scheme.shoulder, goal)
        fa = (0.0, fa[1] + noise[0] * 0.5, fa[2] + noise[1])   # pitch is steadier than yaw at the ground
        since = op.now_ns
        yield from op.press("goal", forearm=fa)
        e = yield from op.wait_for(("goal_reached", "goal_failed", "cmd_rejected"), since, 90.0)
        yield from op.rest(op.p.reaction_s)
        pos = op.look(f"robot:{t.robot}")
        if e is not None and pos is not None and np.linalg.norm(pos[:2] - goal[:2]) < GOAL_ACCEPT_M:
            return
        if op.log.attempts >= MAX_ATTEMPTS:
            return
        op.log.attempts += 1
        op.log.corrections.append(f"t={op.elapsed_s:.1f}s: {e.event if e else 'no answer'}, rover "
                                  f"{np.linalg.norm(pos[:2] - goal[:2]):.2f} m off; point again")


GOAL_ACCEPT_M = 0.6
FSM_TOL_M = 0.01
FSM_TOL_RAD = math.radians(3.0)
COARSE_FROM_M = 0.06
STALL_S = 2.0           # a held fine gesture that brings the tool no closer for this long is let go
TURN_CLEAR_M = 0.15     # the hand turns to its grasp this far above where it goes in
COARSE_WAIT_S = 15.0     # a sustained motion not there by then was misread; stop it and fine-tune
COARSE_WRONG_M = 0.03   # a sustained motion that takes the tool this much further from the goal: stop it
TURN_SWITCH = 0.5       # a turn's axis is let go once its error is below this share of another axis's
TRANSLATION_ROLES = {(0, 1): "G1", (0, -1): "G2", (1, 1): "G3", (1, -1): "G4", (2, 1): "G5", (2, -1): "G6"}
ROTATION_ROLES = {(0, 1): "G1", (0, -1): "G2", (1, 1): "G3", (1, -1): "G4", (2, 1): "G7", (2, -1): "G8"}


def fsm_errors(op: Operator, to=None, turn_to: Rotation | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(translation error, rotation error) as the operator reads them in its method's frames,
    and the frame rotations (the extra thought a frame other than the screen costs). The goals:
    the point ``to`` and the orientation ``turn_to`` (None: no motion of that kind wanted)."""
    t = op.task
    pos, R_TB = op.look(f"robot:{t.robot}"), tool_rotation(op)
    if pos is None or R_TB is None:
        return None
    R_goal = R_TB if turn_to is None else turn_to
    R_CB = Rotation.from_matrix(np.asarray(t.R_CB, float))
    frame = {"C": R_CB, "B": Rotation.identity(), "T": R_TB}
    e_p = frame[t.frames[0]].inv().apply((pos if to is None else np.asarray(to)) - pos)
    w_B = (R_goal * R_TB.inv()).as_rotvec()                       # R_goal = exp(w_B) R_TB
    e_r = frame[t.frames[1]].inv().apply(w_B)                     # w_B = R_FB w_F
    mental = np.array([(frame[f].inv() * R_CB).magnitude() for f in t.frames])
    return e_p, e_r, mental


def tool_rotation(op: Operator) -> Rotation | None:
    """The tool's orientation as the screen shows it (from the state's roll, pitch, yaw)."""
    rpy = op.look(f"rpy:{op.task.robot}")
    return None if rpy is None else orientation(rpy)


def fine_moves(op: Operator, k: int, goal) -> Plan:
    """Fine motion (k 0: translation to the point ``goal``, 1: rotation to the orientation
    ``goal``; MOTIONS[k]): the axis with the largest error, its gesture held until that axis is
    done, then the next, until every axis is within tolerance. Rotations do not commute, so a
    turn's axis is let go once another axis's error is the larger by TURN_SWITCH: the turn goes
    in steps near the shortest one instead of far round it (and a wrist toward its limits).
    Before each, the screen's FSM state is read and set (fsm_set); a hold is let go when the
    screen shows the mode changed under it (a misread switch), and a gesture that moves nothing
    is let go and looked at again."""
    roles, tol = ((TRANSLATION_ROLES, FSM_TOL_M), (ROTATION_ROLES, FSM_TOL_RAD))[k]
    errors = (lambda: fsm_errors(op, to=goal)) if k == 0 else (lambda: fsm_errors(op, turn_to=goal))
    while np.max(np.abs(errors()[k])) >= tol:
        yield from fsm_set(op, MOTIONS[k], FINE)
        e = errors()                                   # the axis chosen from what the screen shows now
        err, mental = e[k], e[2][k]
        axis = int(np.argmax(np.abs(err)))
        if abs(err[axis]) < tol:
            return
        yield from op.rest(op.p.reaction_s * (1.0 + mental / (math.pi / 2)))   # mental rotation
        sign = 1 if err[axis] > 0 else -1
        gesture = op.scheme.gestures[roles[(axis, sign)]]
        best, best_t = abs(errors()[k][axis]), op.now_ns
        while (now := (e := errors()[k])[axis] * sign) >= tol / 2 and fsm_shows(op, MOTIONS[k], FINE) \
                and (k == 0 or now >= TURN_SWITCH * np.max(np.abs(np.delete(e, axis)))):
            if now < best - tol / 4:
                best, best_t = now, op.now_ns
            elif op.now_ns - best_t > STALL_S * 1e9:
                break
            yield Intent(gesture, *REST_ARM)
        yield from op.rest(op.p.transition_s)
        if op.now_ns - best_t > STALL_S * 1e9:
            op.log.corrections.append(f"t={op.elapsed_s:.1f}s: {gesture} moved nothing; look again")


def coarse_moves(op: Operator, to: np.ndarray) -> Plan:
    """Hybrid_All coarse mode (seed 002 §2.3.2): coarse translation set in Idle; per long axis
    one onset starts a sustained motion; G9 stops it near the goal, or as soon as the tool is
    seen going away from the goal (a misread axis or direction: the motion would run on until
    G9); back to fine."""
    yield from fsm_set(op, TRANSLATION, COARSE)
    for axis in range(3):
        e = fsm_errors(op, to)[0]
        if abs(e[axis]) < COARSE_FROM_M:
            continue
        sign = 1 if e[axis] > 0 else -1
        far = float(np.linalg.norm(e)) + COARSE_WRONG_M
        yield from op.press(TRANSLATION_ROLES[(axis, sign)])
        if not _away(op, to, far):
            yield from op.press(TRANSLATION_ROLES[(axis, sign)])    # a second step: faster
        end = op.now_ns + int(COARSE_WAIT_S * 1e9)
        while not _away(op, to, far) and fsm_errors(op, to)[0][axis] * sign > COARSE_FROM_M / 2 and op.now_ns < end:
            yield Intent(op.scheme.rest, *REST_ARM)
        if _away(op, to, far):
            op.log.corrections.append(f"t={op.elapsed_s:.1f}s: the coarse motion goes away from the goal; G9")
        yield from op.press("G9")
    yield from fsm_set(op, TRANSLATION, FINE)


def _away(op: Operator, to: np.ndarray, far: float) -> bool:
    """The tool is seen further than ``far`` from the point ``to``."""
    return float(np.linalg.norm(fsm_errors(op, to)[0])) > far


def fsm_go(op: Operator, to: np.ndarray) -> Plan:
    """Translate the tool to the point ``to`` in the method's translation frame. Hybrid_All
    (seed 002 §2.3.2): coarse along the long axes, then fine; the discrete methods: fine only,
    one axis at a time while the gesture is held."""
    if op.task.fsm_states:
        e = fsm_errors(op, to)
        if e is not None and np.max(np.abs(e[0])) >= COARSE_FROM_M:
            yield from coarse_moves(op, to)
    yield from fine_moves(op, 0, to)


def fsm_shows(op: Operator, motion: str, control: str) -> bool:
    """The screen shows that motion mode, and (with the FSM) that control mode."""
    shown = op.fsm_seen()
    return shown is not None and shown.motion == motion and (not op.task.fsm_states or shown.control == control)


def fsm_set(op: Operator, motion: str, control: str) -> Plan:
    """Seed 002 §2.3.3: the screen shows the FSM's state, "ensuring that the operator can
    accurately monitor the system status". The operator reads it and, where it is not the mode
    wanted, changes it: with the FSM, G9 to Idle first (the modes change only there), then G10
    for the motion mode, G11 for the control mode; then looks again, and makes what the screen
    still does not show again. A screen that differs from the mode the operator last set (a
    misread switch, or a missed one) is a correction."""
    for n in range(MAX_PRESSES):
        while (shown := op.fsm_seen()) is None:          # the screen has shown no state yet
            yield Intent(op.scheme.rest, *REST_ARM)
        if fsm_shows(op, motion, control):
            op.fsm_set_to = (motion, control)
            return
        roles = [r for r, wrong in (("G10", shown.motion != motion),
                                    ("G11", op.task.fsm_states and shown.control != control)) if wrong]
        if n or op.fsm_set_to not in (None, (shown.motion, shown.control)):
            op.log.corrections.append(f"t={op.elapsed_s:.1f}s: the screen shows {fsm_state.label(shown)}; "
                                      f"{' '.join(roles)} {'again' if n else 'to set it'}")
        if op.task.fsm_states and shown.state != IDLE:
            yield from op.press("G9")
        for role in roles:
            yield from op.press(role)
        end = op.now_ns + int(NOTICE_S * 1e9)                # a glance at the screen until it shows the change
        while op.now_ns < end and not fsm_shows(op, motion, control):
            yield Intent(op.scheme.rest, *REST_ARM)


def top_grasp(size: np.ndarray) -> tuple[Rotation | None, np.ndarray, np.ndarray]:
    """A gripper takes a box from above as it points down: its grasp point a little below the
    box's top, approached straight down."""
    return None, np.array([0.0, 0.0, max(-0.005, float(size[2]) / 2 - 0.025)]), np.array([0.0, 0.0, 0.10])


S45 = math.sqrt(0.5)
SIDE_GRASP_R = Rotation.from_matrix([[0, 0, 1], [S45, S45, 0], [-S45, S45, 0]])   # columns: x_T, y_T, z_T in {B}


def side_grasp(size: np.ndarray) -> tuple[Rotation | None, np.ndarray, np.ndarray]:
    """A five-fingered hand takes a standing bottle from the side, as a person does: fingers
    forward (z_T along +x_B), the palm facing -y_B against the bottle, the fingers curling about
    the vertical round it (a turn of about 150° from pointing down, the palm being mounted at
    45° on the flange); the tool frame (at the finger roots) then lies a palm's length ahead of
    the bottle's axis and beside it, low on the bottle; approached along -y_B."""
    radius = float(size[0]) / 2
    offset = np.array([0.05, 0.01 + radius, 0.05 - float(size[2]) / 2])
    return SIDE_GRASP_R, offset, np.array([0.0, 0.08, 0.0])


GRASPS = {"top": top_grasp, "side": side_grasp}


def fsm_pick_place(op: Operator) -> Plan:
    """Seed 002 §3.3's tasks (and seed 004's pick-and-place under Hybrid_All): to the object at
    A (turning the tool to the grasp first, where the grasp asks for it), in, G12 closes, up,
    turn to B's orientation (when the task gives one), over the spot B, down, G12 opens, back
    off; every motion in the method's frames; corrections as under mimicry."""
    t = op.task
    obj, robot = f"object:{t.target}", f"robot:{t.robot}"
    while op.look(obj) is None or tool_rotation(op) is None:
        yield Intent(op.scheme.rest, *REST_ARM)
    while True:
        R_grasp, offset, approach = GRASPS[t.grasp](_size(op))
        at = op.look(obj).copy()
        if R_grasp is not None and (R_grasp * tool_rotation(op).inv()).magnitude() > FSM_TOL_RAD:
            yield from fsm_go(op, at + offset + approach + (0, 0, TURN_CLEAR_M))   # turn clear of the table
            yield from fine_moves(op, 1, R_grasp)
        yield from open_first(op, "G12")        # before going down beside the object: a closed hand's
        yield from fsm_go(op, at + offset + approach)   # curled fingers reach it, and open, sweep it away
        yield from open_first(op, "G12")
        at = op.look(obj).copy()
        yield from fine_moves(op, 0, at + offset)
        yield from op.press_until("G12", lambda: gripper_closed(op))   # a toggle: once it is seen closing, no more
        yield from fine_moves(op, 0, at + offset + (0, 0, 0.10))
        if lifted(op, float(at[2])):
            turn = Rotation.identity()
            if t.goal:
                R_B = Rotation.from_rotvec(t.goal[3:6])
                turn = R_B * tool_rotation(op).inv()
                yield from fine_moves(op, 1, R_B)
            half = float(_size(op)[2]) / 2
            held = op.look(robot) - op.look(obj)                        # where the tool is, from the object
            yield from fsm_go(op, np.array([*t.spot, t.table_top + half + 0.05]) + held)
            yield from fine_moves(op, 0, np.array([*t.spot, t.table_top + half + 0.012]) + held)
            yield from op.press_until("G12", lambda: gripper_open(op))
            back = turn.apply(approach) / np.linalg.norm(approach) * RETREAT_M   # the way it went in
            yield from fine_moves(op, 0, op.look(robot) + back)
            if placed(op):
                return
        if op.log.attempts >= MAX_ATTEMPTS:
            return
        op.log.attempts += 1
        op.log.corrections.append(f"t={op.elapsed_s:.1f}s: not lifted or not on the spot; again")
        if not gripper_open(op):
            yield from op.press_until("G12", lambda: gripper_open(op))
        yield from fine_moves(op, 0, op.look(robot) + (0, 0, 0.06))


WAYPOINT_M = 0.35
TURN_START_RAD = math.radians(20.0)
TURN_STOP_RAD = math.radians(5.0)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


PLANS: dict[str, Callable[[Operator], Plan]] = {
    "MM": mm_pick_place,
    "PG": pg_pick_place,
    "VJ": drive_path,
    "FSM": fsm_pick_place,
    "PG_goal": point_to_goal,
}
