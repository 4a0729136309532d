"""`sleevelink experiment NAME`: the seeds' experiments closed by a simulated operator.

The operator (sim_operator) watches the robots on a simulated clock and forms gestures; its
intended gesture becomes EMG (the simulated sleeve, or real recorded EMG of that gesture from
the test part of a real session), the sleeve's own core classifies it with a model trained on
the training part, and the interpreter's and robots' own cores act on the decisions. All cores
run in this one process, stepped together every TICK_S of simulated time (PyBullet DIRECT):
the same cores the agents run over Zenoh, without the network, so a trial is fast and repeats
exactly. Results are a *simulated operator*'s, never a human study.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor
from contextlib import ExitStack
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from interpreter.config import DEFAULT_FILE, FSM_METHODS, load_config
from interpreter.core import Interpreter
from interpreter.fsm import HYBRID_ALL
from protocol.frames import orientation
from protocol.messages import EmgBlock, GestureDecision, Perception, RobotCommand
from protocol.vocabulary import load_vocabulary
from robot_agents.arm import ArmCore
from robot_agents.rover import RoverCore, RoverParams
from robot_agents.world import World
from runtime.json_file import json_out, write_json
from sim_operator.core import GRASPS, GRIP_SEEN, Operator, Scheme, Task
from sim_operator.population import draw
from sleeve_edge.calibration import calibrate
from sleeve_edge.core import EdgeCore
from sleeve_edge.evaluation import myo_split
from sleeve_edge.settings import defaults_for
from sleeve_edge.sources.myo_readings import FS as MYO_FS
from sleeve_edge.sources.myo_readings import load_session, session_folders
from sleeve_edge.sources.script import ScriptSegment
from sleeve_edge.sources.sim import SimSleeve

LABEL = "simulated operator"
EXECUTION = "cores in one process on one simulated clock (PyBullet DIRECT), not over Zenoh"
TICK_S = 0.05
T0_NS = 1_000_000_000_000
MYO8 = Path(__file__).resolve().parents[1] / "interpreter" / "command_sets" / "myo8.yaml"
PITCH_EDGES = (-60.0,)
SIM_CAL_S = 4.0


# -- EMG in the loop ---------------------------------------------------------------
class Sleeve:
    """Intended gesture -> EMG samples -> the sleeve's EdgeCore -> decisions."""

    fs = MYO_FS

    def __init__(self, model, names: tuple[str, ...]):
        self.core = EdgeCore(model, pitch_edges=PITCH_EDGES)
        self.names = names
        self.errors = 0
        self.windows = 0

    def samples(self, label: int, n: int, forearm, upper_arm) -> np.ndarray:
        raise NotImplementedError

    def step(self, gesture: str, t_ns: int, imu) -> list[GestureDecision]:
        self.core.step(imu)
        label = self.names.index(gesture)
        n = int(round(TICK_S * self.fs))
        x = self.samples(label, n, imu.forearm, imu.upper_arm)
        out = self.core.step(EmgBlock(t_ns=t_ns, fs=self.fs, samples=x, label=label))
        self.windows += len(out)
        self.errors += sum(d.class_name != gesture for d in out)
        return out


class SimEmg(Sleeve):
    """The simulated sleeve (sleeve_edge/sources/sim.py), calibrated like a new user."""

    _models: dict[tuple, object] = {}

    def __init__(self, seed: int, vocabulary: str = "myo8", fs: float = MYO_FS, n_channels: int = 8):
        names = load_vocabulary(vocabulary).names
        self.fs = fs
        self.sim = SimSleeve(len(names), fs, n_channels, seed=seed)
        self.sim.play([ScriptSegment(g, SIM_CAL_S, (0.7, 0.7), (0, 0, 0), (0, -90, 0)) for g in range(len(names))])
        x, labels, _ = self.sim.read(int(SIM_CAL_S * self.fs * len(names)))
        parts = [(x[labels == g], g) for g in range(len(names))]
        key = (seed, vocabulary, fs, n_channels)
        if key not in self._models:
            self._models[key] = calibrate(parts, fs, names, defaults_for(False), "sim")
        super().__init__(self._models[key], names)

    def samples(self, label, n, forearm, upper_arm):
        self.sim.play([ScriptSegment(label, n / self.fs, (0.7, 0.7), tuple(forearm), tuple(upper_arm))])
        return self.sim.read(n)[0]


class DatasetEmg(Sleeve):
    """Real EMG: the model trains on a session's training part (SOURCE.md split); the intended
    gesture plays that session's *test* recordings of the gesture, in order, looping."""

    _models: dict[str, tuple] = {}

    def __init__(self, root: Path, seed: int):
        folders = session_folders(root)
        folder = folders[seed % len(folders)]
        key = str(folder)
        if key not in self._models:
            session = load_session(folder)
            s = defaults_for(False)
            train_raw, test_raw = myo_split(session, session.signals, False)
            model = calibrate(train_raw, session.fs, session.class_names, s, session.id)
            test = {g: np.concatenate([x for x, lab in test_raw if lab == g]) for g in {lab for _, lab in test_raw}}
            self._models[key] = (model, test, session.id)
        model, self.test, self.session = self._models[key]
        self.cursor = {g: 0 for g in self.test}
        super().__init__(model, model.class_names)

    def samples(self, label, n, forearm, upper_arm):
        x, i = self.test[label], self.cursor[label]
        idx = (i + np.arange(n)) % len(x)
        self.cursor[label] = (i + n) % len(x)
        return x[idx].astype(np.float32)


class PerfectKeys:
    """The keyboard-like baseline: every intended command arrives exactly, at the same rate."""

    def __init__(self, *_):
        self.errors = self.windows = 0

    def step(self, gesture: str, t_ns: int, imu) -> list[GestureDecision]:
        self.windows += 1
        return [GestureDecision(t_ns=t_ns, class_name=gesture, confidence=1.0, rho_norm=0.6,
                                pitch_bin=0 if imu.forearm[1] > PITCH_EDGES[0] else 1)]


def make_emg(spec: str, seed: int, vocabulary: str = "myo8"):
    if spec == "sim":
        return SimEmg(seed) if vocabulary == "myo8" else SimEmg(seed, vocabulary, 1000.0, 16)
    if spec == "perfect":
        return PerfectKeys()
    if spec.startswith("dataset:") and vocabulary != "myo8":
        raise SystemExit(f"--emg {spec}: this experiment needs the {vocabulary} vocabulary; use --emg sim")
    if spec.startswith("dataset:"):
        return DatasetEmg(Path(spec.split(":", 1)[1]), seed)
    raise SystemExit(f"--emg {spec}: expected sim, perfect or dataset:PATH")


# -- metrics -------------------------------------------------------------------------
@dataclass
class Track:
    xy: list
    trans_m: float = 0.0
    rot_rad: float = 0.0
    last: tuple | None = None

    def add(self, pose) -> None:
        """One pose (x, y, z, roll, pitch, yaw): the paths grow by the step's distance and by the
        angle of the rotation between the two orientations (not by the change of Euler angles,
        which jump near a pointing-down or horizontal tool)."""
        p, r = np.asarray(pose[:3]), orientation(pose[3:6])
        if self.last is not None:
            self.trans_m += float(np.linalg.norm(p - self.last[0]))
            self.rot_rad += float((r * self.last[1].inv()).magnitude())
        self.last = (p, r)
        self.xy.append((float(p[0]), float(p[1])))


# -- pick-place (seed 004) -----------------------------------------------------------
PICK_TARGET = "cube"
PICK_SPOT = (0.42, -0.05)
PLACED_WITHIN_M = 0.05
TURNED_WITHIN_RAD = 0.1     # and, where the task turns it, the tool within this of its orientation at B
PICK_TIMEOUT_S = 150.0
ARM_SCHEME = {"scan": "ulnar_deviation", "pick": "radial_deviation", "move": "wrist_flexion",
              "close": "fist", "open": "wrist_extension"}
PICK_PLANS = {"MM": "MM", "PG": "PG", "FSM": "FSM"}   # method -> the operator's plan
DISTURB_AFTER_NS = 800_000_000
CAMERA = (1.4, 0.0, 0.9)     # the operator's screen: a camera across the table


def pick_place_trial(method: str, seed: int, emg, disturb: tuple | None = None) -> dict[str, Any]:
    """One trial; ``emg`` a spec (make_emg) or a sleeve; ``disturb`` (dx, dy) pushes the object
    that far just after the operator first lets go."""
    if method == "FSM":   # seed 002's twelve gestures: the FSM set of the 16-gesture vocabulary
        cfg, roles = fsm_config(HYBRID_ALL, "front", "gripper")
    else:
        cfg, roles = replace(load_config(MYO8), initial_set="arm1"), ARM_SCHEME
    return {"method": method, **arm_trial(cfg, roles, PICK_PLANS[method], seed, emg, disturb=disturb)}


def arm_trial(cfg, roles: dict, plan: str, seed: int, emg, task: str = "pick-place", world: str = "table.yaml",
              target: str = PICK_TARGET,
              view: str = "front", method: str = HYBRID_ALL, camera=CAMERA, turn=None, grasp: str = "top",
              timeout_s: float = PICK_TIMEOUT_S, disturb: tuple | None = None) -> dict[str, Any]:
    """The operator moves ``target`` from where it lies to PICK_SPOT with the arm, under ``plan``,
    taking it by ``grasp`` (sim_operator GRASPS); with ``turn`` (a rotation vector about {B}'s
    axes) the tool must arrive turned by it from its grasp. The FSM plan drives ``method``
    (seed 002 §3.3) from the ``view`` camera. Metrics of the trial."""
    params = draw(np.random.default_rng(seed))
    interp = Interpreter(cfg)
    arm = ArmCore("arm1", world)
    sleeve = make_emg(emg, seed, cfg.vocabulary.name) if isinstance(emg, str) else emg
    try:
        arm.now_ns = T0_NS
        arm.run(0.3)
        st = arm.state()
        R_grasp = GRASPS[grasp](arm._true_size(target))[0] or orientation(st.pose[3:6])
        goal_R = Rotation.from_rotvec(turn) * R_grasp if turn is not None else None
        R_BC = np.array(VIEWS[view], float)
        frames = tuple(f if f != "hybrid" else ("C" if arm.world.end_effector == "gripper" else "T")
                       for f in FSM_METHODS[method])
        goals = Task(task, robot="arm1", target=target, spot=PICK_SPOT, table_top=arm.world.table_top,
                     R_CB=tuple(map(tuple, R_BC.T)), method=method, frames=frames, fsm_states=method == HYBRID_ALL,
                     grasp=grasp, goal=(*PICK_SPOT, arm.world.table_top, *goal_R.as_rotvec()) if goal_R is not None else ())
        op = Operator(params, Scheme(roles, tuple(cfg.robots["arm1"].shoulder), camera), goals, plan, seed=seed)
        op.step(interp.state_message(arm.now_ns))   # the screen shows the interpreter's state from the start
        track, collisions, table_contacts, released, any_held = Track([]), 0, 0, None, False
        was_closure, let_go_R = 0.0, None
        t = arm.now_ns
        while not op.log.done and (t - T0_NS) / 1e9 < timeout_s:
            t += int(TICK_S * 1e9)
            evs = arm.run((t - arm.now_ns) / 1e9)
            if disturb is not None and released is not None and t - released >= DISTURB_AFTER_NS:
                _push(arm, target, disturb)                         # once, just after the first release
                disturb = None
            st = arm.state()
            track.add(st.pose)
            scene = Perception(t_ns=t, objects=tuple(
                {"id": o, "cls": o, "position": tuple(float(v) for v in arm.sim.object_position(o)),
                 "size": tuple(float(v) for v in arm._true_size(o))} for o in arm.sim.objects))
            for m in (st, scene):
                op.step(m, "arm1")
            interp.step(st, "arm1")
            seen = arm.perception(t)
            if seen is not None:
                interp.step(seen, "arm1")
            for e in evs:
                op.step(e, "arm1")
                interp.step(e, "arm1")
                collisions += e.event == "guard_tripped" and e.data.get("guard") == "contact"
                table_contacts += e.event == "guard_tripped" and arm.world.table in e.data.get("touched", ())
            closure = st.extra.get("gripper_closure", 0.0)
            if closure < GRIP_SEEN <= was_closure:                     # the fingers open: a let-go
                let_go_R = orientation(st.pose[3:6])
            was_closure = closure
            intent, imu = op.act(t)
            if released is None and arm.held is None and any_held:   # the first let-go
                released = t
            any_held = any_held or arm.held is not None
            for e in _operate(sleeve, interp, arm, "arm1", intent.gesture, t, imu):
                op.step(e, "arm1")
        arm.run(1.0)
        st = arm.state()
        rest = arm.sim.object_position(target)
        err = float(np.linalg.norm(np.asarray(rest[:2]) - np.asarray(PICK_SPOT)))
        on_table = abs(rest[2] - (arm.world.table_top + arm._true_size(target)[2] / 2)) < 0.01
        turned = {}
        if goal_R is not None:   # the tool's orientation as it last let go of the object
            R1 = let_go_R or orientation(st.pose[3:6])
            turned = {"goal_error_rad": round(float((goal_R * R1.inv()).magnitude()), 4)}
        failures = [why for why, bad in (("operator not done", not op.log.done), ("not resting on the table", not on_table),
                                         (f"over {PLACED_WITHIN_M * 100:g} cm off the spot", err >= PLACED_WITHIN_M),
                                         ("still held", arm.held is not None),
                                         (f"turned over {TURNED_WITHIN_RAD:g} rad off",
                                          turned.get("goal_error_rad", 0.0) >= TURNED_WITHIN_RAD)) if bad]
        return {"task": task, "seed": seed, "operator_level": params.level, "success": not failures,
                "time_s": round(op.elapsed_s, 3), "attempts": op.log.attempts,
                "placement_error_m": round(err, 4), **turned, "translational_path_m": round(track.trans_m, 4),
                "rotational_path_rad": round(track.rot_rad, 4), "collisions": int(collisions),
                "table_contacts": int(table_contacts),
                "corrections": list(op.log.corrections), "failures": failures,
                "decision_error_rate": round(sleeve.errors / max(sleeve.windows, 1), 4),
                "trajectory_xy": track.xy[::4], "object_xy": [float(rest[0]), float(rest[1])]}
    finally:
        arm.close()


def _operate(sleeve, interp, robot, rid: str, gesture: str, t: float, imu) -> list:
    """One operator turn through the real chain: the arm angles to the interpreter, the sleeve's
    decisions through it, the commands for ``rid`` applied by its robot; back, what the operator's
    screen shows of it: the robot's events and the interpreter's state (its FSM mode)."""
    shown = [out for (kind, _), out in interp.step(imu) if kind == "state"]
    for d in sleeve.step(gesture, t, imu):
        for (kind, target), out in interp.step(d):
            if kind == "cmd" and target == rid:
                shown += robot.handle(out, robot.now_ns)
            elif kind == "state":
                shown.append(out)
    return shown


def _push(arm: ArmCore, oid: str, dxy) -> None:
    """A scripted disturbance: someone moves the object (tests the operator's correction)."""
    import pybullet as p
    body = arm.sim.objects[oid]
    pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=arm.sim.client)
    p.resetBasePositionAndOrientation(body, (pos[0] + dxy[0], pos[1] + dxy[1], pos[2]), orn,
                                      physicsClientId=arm.sim.client)


# -- path (seed 003) -----------------------------------------------------------------
PATH = ((1.0, -1.5), (2.0, -0.45), (5.4, -0.45), (6.0, -1.5))   # around both course obstacles
ROVER_SCHEME = {"forward": "fist", "left": "wrist_flexion", "right": "wrist_extension", "goal": "radial_deviation"}
FIELD_CAMERA = (0.0, -1.5, 2.5)   # the operator's view from behind the start, above
PATH_TIMEOUT_S = 120.0
GOAL_WITHIN_M = 0.6            # a rover trial succeeds when it stops this close to the end of the path
FELL_M = 0.08                  # and it never sank this far below where it started (off a deck's ledge)
# method -> (command sets, the EMG it forces; None: --emg). seed 003's basic set is the Myo's own
# (fist, wave in, wave out: myo8's fist and wrist flexion / extension); seed 000's Table I set
# drives the rover with the same gestures among sixteen (biosleeve16); the keyboard-like
# baseline decides every intended command exactly
PATH_METHODS = {"basic": (MYO8, None), "table1": (DEFAULT_FILE, None), "keyboard": (MYO8, "perfect")}


def path_error(xy: np.ndarray, path=PATH) -> float:
    """Mean distance of the trajectory's points to the marked polyline."""
    def dist(p):
        best = math.inf
        for a, b in zip(path, path[1:]):
            a, b = np.asarray(a), np.asarray(b)
            u = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
            best = min(best, float(np.linalg.norm(a + u * (b - a) - p)))
        return best
    return float(np.mean([dist(p) for p in xy]))


def path_trial(method: str, seed: int, emg: str, disturb: tuple | None = None, course=PATH,
               plan: str = "VJ", task: str = "path", on_ground: bool = True, peers: dict | None = None
               ) -> dict[str, Any]:
    """Rover A from the course's first point along it (``on_ground``: from the ground there; else
    from the world's start for rover1, which lies on course[0]). ``peers``: other rovers' poses,
    mirrored as rover A's shell mirrors them."""
    rng = np.random.default_rng(seed)
    params = draw(rng)
    sets, forced = PATH_METHODS.get(method, (MYO8, None))
    cfg = replace(load_config(sets), initial_set="rover1")
    interp = Interpreter(cfg)
    rover = RoverCore("rover1", World.load("field.yaml"),
                      RoverParams(start=((*course[0], 0.0), 0.0) if on_ground else None))
    for rid, pose in (peers or {}).items():
        rover.set_peer(rid, "rover", pose)
    sleeve = make_emg(forced or emg, seed, cfg.vocabulary.name)
    try:
        scheme = Scheme(ROVER_SCHEME, tuple(cfg.robots["rover1"].shoulder), FIELD_CAMERA)
        op = Operator(params, scheme, Task(task, robot="rover1", path=course), plan, seed=seed)
        rover.now_ns = T0_NS
        track, collisions, guard_trips, was_touching = Track([]), 0, 0, set()
        z0 = lowest = rover.state().pose[2]
        t = T0_NS
        while not op.log.done and (t - T0_NS) / 1e9 < PATH_TIMEOUT_S:
            t += int(TICK_S * 1e9)
            evs = rover.run((t - rover.now_ns) / 1e9)
            if disturb is not None and abs((t - T0_NS) / 1e9 - disturb[0]) < TICK_S / 2:
                _shove(rover, disturb[1])
            st = rover.state()
            track.add(st.pose)
            lowest = min(lowest, st.pose[2])
            op.step(st, "rover1")
            interp.step(st, "rover1")
            touching = _touching(rover)
            collisions += bool(touching - was_touching)          # a new contact with an obstacle or wall
            was_touching = touching
            for e in evs:
                op.step(e, "rover1")
                guard_trips += e.event == "guard_tripped"       # the guard stopped it first
            intent, imu = op.act(t)
            _operate(sleeve, interp, rover, "rover1", intent.gesture, t, imu)
        xy = np.array(track.xy)
        end = np.asarray(track.xy[-1])
        goal_err = float(np.linalg.norm(end - np.asarray(course[-1])))
        falls = int(z0 - lowest > FELL_M)
        return {"method": method, "task": task, "seed": seed, "operator_level": params.level,
                "success": bool(op.log.done and goal_err < GOAL_WITHIN_M and not falls),
                "time_s": round(op.elapsed_s, 3),
                "attempts": op.log.attempts,
                **({"path_error_m": round(path_error(xy, course), 4)} if plan == "VJ" else {}), "goal_error_m": round(goal_err, 4),
                "translational_path_m": round(track.trans_m, 4), "rotational_path_rad": round(track.rot_rad, 4),
                "collisions": int(collisions), "falls": falls, "guard_trips": int(guard_trips),
                "corrections": list(op.log.corrections),
                "decision_error_rate": round(sleeve.errors / max(sleeve.windows, 1), 4),
                "trajectory_xy": track.xy[::4]}
    finally:
        rover.world.close()


# -- field (seed 000 §V): the obstacle course and the bridge, by VJ and by PG ---------------
COURSE = ((1.0, -1.5), (2.0, -0.45), (5.4, -0.45), (6.0, -1.5))   # VJ: the operator's own route
BRIDGE = ((2.0, 2.0), (4.6, 2.0))   # rover A's start on deck_west, over rover B, to deck_east
BRIDGE_GAP_M = 1.75                 # rover B's SP straight from its start: its deck centred on y = 2.0
FIELD_METHODS = {"VJ": "VJ", "PG": "PG_goal"}


def rover_b_in_the_gap() -> tuple:
    """Rover B drives into the bridge gap by SP straight, as on the field day (scripted: the
    operator drives rover A); its pose there."""
    b = RoverCore("rover2", World.load("field.yaml"), RoverParams())
    try:
        b.now_ns = T0_NS
        b.handle(RobotCommand(t_ns=T0_NS, seq=1, ctype="SP", name="straight", args={"distance": BRIDGE_GAP_M},
                              source="experiment", ttl_ms=500, decision_t_ns=T0_NS), T0_NS)
        b.run(8.0)
        return tuple(b.state().pose)
    finally:
        b.world.close()


FIELD_TASKS = {
    "obstacle course": lambda method, seed, emg: path_trial(method, seed, emg, course=COURSE,
                                                            plan=FIELD_METHODS[method], task="field: obstacle course"),
    "bridge": lambda method, seed, emg: path_trial(method, seed, emg, course=BRIDGE, plan=FIELD_METHODS[method],
                                                   task="field: bridge", on_ground=False,
                                                   peers={"rover2": rover_b_in_the_gap()}),
}


def field_trial(method: str, seed: int, emg: str, task: str = "obstacle course") -> dict[str, Any]:
    return FIELD_TASKS[task](method, seed, emg)


def _touching(rover) -> set[str]:
    """Static boxes (obstacles, walls) the rover's body is in contact with, from PyBullet."""
    w = rover.world
    return {w.names.get(c[2], "") for c in rover.p.getContactPoints(bodyA=rover.body)} & set(obstacles(w))


def obstacles(world) -> tuple[str, ...]:
    """The course's obstacles and walls (the boxes a rover must not touch)."""
    return tuple(b.id for b in world.spec.statics if b.id.startswith("course_"))


def _shove(rover, dxy) -> None:
    """A scripted disturbance: the rover is pushed sideways."""
    pos, orn = rover.p.getBasePositionAndOrientation(rover.body)
    rover.p.resetBasePositionAndOrientation(rover.body, (pos[0] + dxy[0], pos[1] + dxy[1], pos[2]), orn)


# -- fsm-frames (seed 002 Table 1) --------------------------------------------------
FSM_SET = "arm1_fsm"
VIEWS = {"front": ((0, 1, 0), (0, 0, 1), (1, 0, 0)),     # rows x_C, y_C, z_C in {B} (seed 002 Fig. 6)
         "side": ((-1, 0, 0), (0, 0, 1), (0, 1, 0))}     # a camera on +y_B looking back along -y_B
FSM_TASKS = {1: ("gripper", "front"), 2: ("gripper", "side"), 3: ("dexterous_hand", "front"),
             4: ("dexterous_hand", "side")}
FSM_WORLD = {"gripper": "table.yaml", "dexterous_hand": "table_hand.yaml"}
FSM_OBJECT = {"gripper": ("cube", "top"), "dexterous_hand": ("bottle", "side")}   # seed 002: a box, a bottle
FSM_TIMEOUT_S = 300.0
# From A to B the tool turns by 30° about the vertical (a rotation vector, rad), clockwise seen
# from above: the way the arm's base swings from A (20° left of its x axis) to B (7° right).
# Turned the other way, the wrist turns 57° against the swing, and holding the hand's side
# grasp the Panda's joint 5 reaches its limit on the way (docs/experiments.md).
FSM_TURN = (0.0, 0.0, math.radians(-30))
FSM_METHOD_NAMES = tuple(FSM_METHODS)   # seed 002 §3.3, in its order


def fsm_config(method: str, view: str, ee: str):
    """The default (16-gesture) config with its FSM set active, driven by ``method`` from that
    camera view; and the operator's role -> gesture table (G1..G12)."""
    import msgspec
    cfg = load_config()
    cs = cfg.sets[FSM_SET]
    fsm = msgspec.structs.replace(cs.fsm, method=method, R_BC=np.array(VIEWS[view], float), end_effector=ee)
    cfg = replace(cfg, sets={**cfg.sets, FSM_SET: replace(cs, fsm=fsm)}, initial_set=FSM_SET)
    return cfg, {role: g for g, role in cs.fsm.roles.items()}


def fsm_trial(method: str, seed: int, emg: str, task_no: int = 1) -> dict[str, Any]:
    """Seed 002 §3.3 task ``task_no``: the box (gripper) or the bottle (dexterous hand) from A to
    B, arriving turned by FSM_TURN, by ``method`` from the task's camera view."""
    ee, view = FSM_TASKS[task_no]
    cfg, roles = fsm_config(method, view, ee)
    camera = tuple(np.array(VIEWS[view], float)[2] * 1.5 + (0.4, 0, 0.3))
    target, grasp = FSM_OBJECT[ee]
    return {"method": method, **arm_trial(cfg, roles, "FSM", seed, emg, fsm_task_name(task_no), world=FSM_WORLD[ee],
                                          target=target, view=view, method=method, camera=camera, turn=FSM_TURN,
                                          grasp=grasp, timeout_s=FSM_TIMEOUT_S)}


def fsm_task_name(task_no: int) -> str:
    ee, view = FSM_TASKS[task_no]
    return f"task {task_no} ({ee}, {view} camera)"


def anova(trials: list[dict], field: str = "time_s") -> list[dict]:
    """One-way ANOVA across methods, per task (seed 002 Table 1's F and p)."""
    from scipy.stats import f_oneway
    out = []
    for task in sorted({t["task"] for t in trials}):
        groups = [[t[field] for t in trials if t["task"] == task and t["method"] == m]
                  for m in sorted({t["method"] for t in trials})]
        groups = [g for g in groups if len(g) > 1]
        if len(groups) > 1:
            r = f_oneway(*groups)
            out.append({"task": task, "metric": field, "F": round(float(r.statistic), 3), "p": float(r.pvalue)})
    return out


# -- report --------------------------------------------------------------------------
FIELDS = ("success_rate", "time_s", "attempts", "placement_error_m", "path_error_m", "goal_error_m",
          "goal_error_rad", "translational_path_m", "rotational_path_rad", "collisions", "falls", "guard_trips",
          "decision_error_rate")
PAPER = {("pick-place", "any"): {"source": "seed 004 (people)", "success_rate": 0.88, "time_s": 53.48,
                                 "attempts": 2.24, "placement_error_m": 0.0673},
         ("path", "keyboard - gestures"): {"source": "seed 003 (people)", "time_s_saved_by_gestures": 23.7}}


# seed 002 Table 1 (15 people): per task and metric, mean (sd) for FSM_METHOD_NAMES in order,
# then the paper's one-way ANOVA F(4, 70) and p
TABLE1 = {
    (1, "time_s"): (((101.4, 12.6), (110.1, 16.1), (110.0, 15.8), (119.5, 15.5), (129.7, 15.2)), 7.67, "<0.001"),
    (1, "translational_path_m"): (((1.87, 0.21), (1.99, 0.25), (1.98, 0.27), (2.08, 0.35), (2.37, 0.33)), 6.58, "<0.001"),
    (1, "rotational_path_rad"): (((3.57, 0.38), (3.60, 0.43), (3.62, 0.46), (3.98, 0.43), (3.78, 0.36)), 2.51, "0.051"),
    (2, "time_s"): (((125.6, 13.6), (134.7, 11.9), (131.1, 15.9), (142.9, 14.3), (154.9, 19.1)), 8.51, "<0.001"),
    (2, "translational_path_m"): (((2.22, 0.20), (2.35, 0.28), (2.33, 0.26), (2.51, 0.28), (2.52, 0.27)), 3.55, "0.011"),
    (2, "rotational_path_rad"): (((5.00, 0.48), (4.96, 0.43), (4.99, 0.54), (5.33, 0.42), (5.12, 0.46)), 1.64, "0.173"),
    (3, "time_s"): (((81.8, 14.1), (90.9, 10.9), (100.1, 12.6), (106.1, 13.8), (110.9, 13.2)), 12.31, "<0.001"),
    (3, "translational_path_m"): (((1.87, 0.29), (2.08, 0.42), (2.07, 0.41), (2.14, 0.38), (2.20, 0.34)), 1.71, "0.157"),
    (3, "rotational_path_rad"): (((3.13, 0.49), (3.20, 0.46), (3.57, 0.35), (3.62, 0.55), (3.25, 0.51)), 3.24, "0.017"),
    (4, "time_s"): (((104.7, 15.2), (109.5, 13.4), (115.6, 14.8), (116.5, 16.4), (123.3, 17.6)), 3.13, "0.021"),
    (4, "translational_path_m"): (((2.52, 0.29), (2.51, 0.37), (2.53, 0.29), (2.79, 0.43), (3.09, 0.38)), 7.6, "<0.001"),
    (4, "rotational_path_rad"): (((3.64, 0.38), (3.72, 0.38), (4.00, 0.37), (3.99, 0.40), (3.68, 0.35)), 3.34, "0.015"),
}


def table1(summary: list[dict], tests: list[dict]) -> list[dict]:
    """Seed 002 Table 1's layout: per task and metric, each method's mean (sd), ours beside the
    paper's, and both ANOVAs."""
    rows = []
    for (k, metric), (paper, F, p) in TABLE1.items():
        task = fsm_task_name(k)
        ours = {e["method"]: e[metric] for e in summary if e["task"] == task and metric in e}
        if not ours:
            continue
        test = next((a for a in tests if a["task"] == task and a["metric"] == metric), {})
        rows.append({"task": task, "metric": metric, "lowest": min(ours, key=lambda m: ours[m]["mean"]),
                     "ours": ours, "ours_F": test.get("F"), "ours_p": test.get("p"),
                     "paper": {m: {"mean": mu, "sd": sd} for m, (mu, sd) in zip(FSM_METHOD_NAMES, paper)},
                     "paper_F": F, "paper_p": p, "paper_source": "seed 002 Table 1 (15 people)"})
    return rows


def not_fastest(summary: list[dict], table: list[dict], trials: list[dict]) -> list[dict]:
    """Seed 002 finds Hybrid_All the fastest method on every task; where ours is not (``table``,
    table1's rows: the time row's lowest mean), the report says so and why: Hybrid_All's and the
    fastest method's figures that explain a mean time (from ``summary``: the mean, attempts,
    windows the classifier misread; from the trials: successes, a failure counting at its
    timeout, the mean over successful trials and the median), and a line of them."""
    out = []
    for row in table:
        if row["metric"] != "time_s" or HYBRID_ALL not in row["ours"] or row["lowest"] == HYBRID_ALL:
            continue
        task, fastest = row["task"], row["lowest"]
        figures = {m: _time_figures(next(e for e in summary if (e["task"], e["method"]) == (task, m)),
                                    [t for t in trials if (t["task"], t["method"]) == (task, m)])
                   for m in (HYBRID_ALL, fastest)}
        a, b = figures[HYBRID_ALL], figures[fastest]
        out.append({"task": task, "fastest": fastest, "figures": figures, "why": (
            f"{task}: Hybrid_All {a['time_s']} s against {fastest}'s {b['time_s']} s; successes {a['successes']} "
            f"against {b['successes']} (a failure counts at its {FSM_TIMEOUT_S:g} s timeout); attempts {a['attempts']} "
            f"against {b['attempts']}; windows misread {a['decision_error_rate']:.1%} against "
            f"{b['decision_error_rate']:.1%}; successful trials {a['time_s_of_successes']} s against "
            f"{b['time_s_of_successes']} s; medians {a['median_time_s']} s against {b['median_time_s']} s")})
    return out


def _time_figures(entry: dict, ts: list[dict]) -> dict[str, Any]:
    """One method's figures behind its mean time on a task: its summary ``entry`` and its trials."""
    ok = [t["time_s"] for t in ts if t["success"]]
    return {"time_s": round(entry["time_s"]["mean"], 1), "successes": f"{len(ok)}/{entry['n_trials']}",
            "attempts": round(entry["attempts"]["mean"], 2),
            "decision_error_rate": entry.get("decision_error_rate", {"mean": 0.0})["mean"],
            "time_s_of_successes": round(float(np.mean(ok)), 1) if ok else None,
            "median_time_s": round(float(np.median([t["time_s"] for t in ts])), 1)}


def summarise(trials: list[dict]) -> list[dict]:
    out = []
    for key in sorted({(t["task"], t["method"]) for t in trials}):
        ts = [t for t in trials if (t["task"], t["method"]) == key]
        entry: dict[str, Any] = {"task": key[0], "method": key[1], "n_trials": len(ts), "operator": LABEL}
        for f in FIELDS:
            vals = [float(t["success"]) for t in ts] if f == "success_rate" else \
                [t[f] for t in ts if f in t and t[f] is not None]
            if vals:
                entry[f] = {"mean": round(float(np.mean(vals)), 4), "sd": round(float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0, 4)}
        out.append(entry)
    return out


SECOND_METRIC = {"placement_error_m": "placement error (cm)", "path_error_m": "mean distance to the path (cm)",
                 "goal_error_m": "goal error (cm)"}
MARKS = {"pick-place": ("marked spot", ((PICK_SPOT,),)), "fsm-frames": ("B", ((PICK_SPOT,),)),
         "path": ("marked path", (PATH,)), "field": ("routes (VJ) and goals", (COURSE, BRIDGE))}


def plot(trials: list[dict], path: Path, title: str) -> None:
    """Box plots per task and method (time, the task's error) and trajectories on a top view;
    the title gives each method's success rate."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    methods = list(dict.fromkeys(t["method"] for t in trials))
    tasks = sorted({t["task"] for t in trials})
    metric = next(m for m in SECOND_METRIC if all(m in t for t in trials))
    colours = dict(zip(methods, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(17, 5.2))
    for ax, value, label in ((a, lambda t: t["time_s"], "time to complete (s)"),
                             (b, lambda t: 100 * t[metric], SECOND_METRIC[metric])):
        for ti, task in enumerate(tasks):
            for mi, m in enumerate(methods):
                vals = [value(t) for t in trials if t["task"] == task and t["method"] == m]
                if vals:
                    box = ax.boxplot([vals], positions=[ti * (len(methods) + 1) + mi], widths=0.7,
                                     patch_artist=True)
                    box["boxes"][0].set_facecolor(colours[m])
        ax.set_xticks([ti * (len(methods) + 1) + (len(methods) - 1) / 2 for ti in range(len(tasks))],
                      [task.replace(" camera", "").replace("dexterous_hand", "hand").replace(" (", "\n(")
                       for task in tasks])
        ax.set_ylabel(label)
        ax.set_xlabel("task" if len(tasks) > 1 else "")
        ax.set_title(label.split(" (")[0] + " per trial, by method")
    a.legend(handles=[plt.Rectangle((0, 0), 1, 1, color=colours[m]) for m in methods], labels=methods, fontsize=8)
    for m in methods:
        for i, t in enumerate(x for x in trials if x["method"] == m):
            xy = np.array(t["trajectory_xy"])
            c.plot(xy[:, 0], xy[:, 1], color=colours[m], alpha=0.5, label=m if i == 0 else None)
    if title in MARKS:
        name, lines = MARKS[title]
        for i, pts in enumerate(np.array(line) for line in lines):
            c.plot(pts[:, 0], pts[:, 1], "kx--", markersize=10, label=name if i == 0 else None)
    c.set_xlabel("x (m)")
    c.set_ylabel("y (m)")
    c.set_aspect("equal", adjustable="datalim")
    c.legend(fontsize=8)
    c.set_title("trajectories, top view")
    n = len(trials) // max(len(methods) * len(tasks), 1)
    rates = ", ".join(f"{m} {100 * np.mean([t['success'] for t in trials if t['method'] == m]):.0f} %"
                      for m in methods)
    fig.suptitle(f"{title}: {n} trials per method and task, success {rates} — {LABEL}, not a human study")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# methods the recorded EMG cannot drive: the dataset's seven gestures are not seed 002's twelve
NEEDS_SIM = {"FSM": "seed 002's FSM needs twelve gestures; the recorded sessions hold seven (--emg sim)",
             "table1": "seed 000's Table I set is the 16-gesture vocabulary; the recorded sessions hold seven "
                       "(--emg sim)"}


def skipped(methods: tuple, emg: str, only: tuple = ()) -> dict[str, str]:
    """The methods a run with this EMG leaves out, each with the reason (none that --methods names:
    those run, or fail with the reason)."""
    return {m: NEEDS_SIM[m] for m in methods if m in NEEDS_SIM and emg.startswith("dataset:") and not only}


def per_method(methods: tuple, trial, tasks: tuple = ()):
    """The trials (calls, run by ``run``) of each method (of ``only``) and seed, on each of
    ``tasks`` (of ``only_tasks``; trial's 4th argument) or on the experiment's one task."""
    def trials_of(trials: int, emg: str, seed: int, only=(), only_tasks=()) -> list[partial]:
        runs = [m for m in methods if (not only or m in only) and m not in skipped(methods, emg, only)]
        picked = [(k,) for k in tasks if not only_tasks or k in only_tasks]
        return [partial(trial, m, seed + i, emg, *task) for task in (picked or [()])
                for m in runs for i in range(trials)]
    return trials_of


# experiments of one trial per method and seed: (methods, trial(method, seed, emg))
TRIALS = {"pick-place": (tuple(PICK_PLANS), pick_place_trial),
          "path": (tuple(PATH_METHODS), path_trial),
          "field": (tuple(FIELD_METHODS), field_trial)}
TASKS = {"field": tuple(FIELD_TASKS), "fsm-frames": tuple(FSM_TASKS)}   # experiments of several tasks (the trial's 4th argument)
EXPERIMENTS = {**{name: per_method(*t, TASKS.get(name, ())) for name, t in TRIALS.items()},
               "fsm-frames": per_method(FSM_METHOD_NAMES, fsm_trial, TASKS["fsm-frames"])}


def report(name: str, trials: int, emg: str, seed: int, results: list[dict], only: tuple = (),
           only_tasks: tuple = ()) -> dict[str, Any]:
    summary = summarise(results)
    tests = anova(results) + anova(results, "translational_path_m") + anova(results, "rotational_path_rad")
    return {"experiment": name, "operator": LABEL, "emg": emg, "n_trials": trials, "seed": seed,
            "execution": EXECUTION, "tasks": list(only_tasks or TASKS.get(name, ())),
            "skipped": skipped(TRIALS[name][0], emg, only) if name in TRIALS else {},
            "methods": summary, "paper": [{"task": k[0], **v} for k, v in PAPER.items() if k[0] == name],
            "anova": tests, **(fsm_tables(summary, tests, results) if name == "fsm-frames" else {}),
            "trials": results}


def fsm_tables(summary: list[dict], tests: list[dict], results: list[dict]) -> dict[str, list[dict]]:
    """fsm-frames' own parts of the report: seed 002 Table 1's layout, and where Hybrid_All is not
    the fastest."""
    table = table1(summary, tests)
    return {"table1": table, "hybrid_all_not_fastest": not_fastest(summary, table, results)}


def run(name: str, trials: int, emg: str, seed: int, only: tuple = (), on_trial=lambda r, done: None,
        jobs: int = 1, only_tasks: tuple = ()) -> dict:
    """All trials (of ``only`` methods and ``only_tasks``, when given), in order; ``on_trial(result,
    results so far)`` after each (progress, partial JSON). ``jobs`` > 1 runs them in that many
    processes: each trial is seeded and owns its physics, so the results are the same, only
    sooner on a machine with the cores."""
    calls = EXPERIMENTS[name](trials, emg, seed, only, only_tasks)
    results: list[dict] = []
    with ExitStack() as stack:
        if jobs > 1:
            pool = stack.enter_context(ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")))
            done = pool.map(_call, calls)
        else:
            done = map(_call, calls)
        for r in done:
            results.append(r)
            on_trial(r, results)
    return report(name, trials, emg, seed, results, only, only_tasks)


def _call(trial: partial) -> dict[str, Any]:
    return trial()


def positive_int(text: str) -> int:
    n = int(text)
    if n < 1:
        raise argparse.ArgumentTypeError(f"{n}: must be at least 1")
    return n


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sleevelink experiment", description=__doc__.split("\n\n")[0])
    p.add_argument("name", choices=sorted(EXPERIMENTS))
    p.add_argument("--trials", type=positive_int, default=5)
    p.add_argument("--emg", default="sim", help="sim, dataset:PATH (myo-readings) or perfect (every intended "
                   "gesture decided exactly: the keyboard-like baseline)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--methods", default="", help="comma-separated subset of the experiment's methods")
    p.add_argument("--tasks", default="", help="comma-separated subset of the experiment's tasks "
                   "(fsm-frames: 1-4; field: obstacle course, bridge)")
    p.add_argument("--jobs", type=positive_int, default=1, help="trials run in this many processes at once (default 1)")
    p.add_argument("--json", type=json_out)
    p.add_argument("--plot", type=Path)
    return p


def subset(parser: argparse.ArgumentParser, flag: str, asked: str, known: tuple, name: str) -> tuple:
    """The known items a comma-separated --methods / --tasks names, in the experiment's order; an
    unknown one is a usage error naming it (exit 2)."""
    by_name = {str(k): k for k in known}
    words = [w.strip() for w in asked.split(",") if w.strip()]
    if unknown := [w for w in words if w not in by_name]:
        parser.error(f"argument --{flag}: {', '.join(unknown)}: not a {flag[:-1]} of {name} "
                     f"({', '.join(by_name) or 'it has one'})")
    return tuple(k for w, k in by_name.items() if w in words)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    a = parser.parse_args(argv)
    only = subset(parser, "methods", a.methods, TRIALS[a.name][0] if a.name in TRIALS else FSM_METHOD_NAMES, a.name)
    only_tasks = subset(parser, "tasks", a.tasks, TASKS.get(a.name, ()), a.name)

    def progress(r: dict, done: list[dict]) -> None:
        print(f"trial {len(done)}: {r['task']} {r['method']} seed {r['seed']} success {r['success']} "
              f"time {r['time_s']:.1f} s attempts {r['attempts']}", flush=True)
        if a.json:  # a partial report survives an interrupted run
            write_json(a.json, report(a.name, a.trials, a.emg, a.seed, done, only, only_tasks), indent=1)

    rep = run(a.name, a.trials, a.emg, a.seed, only, progress, a.jobs, only_tasks)
    for e in rep["methods"]:
        cells = "  ".join(f"{f} {e[f]['mean']:.3g} ({e[f]['sd']:.2g})" for f in FIELDS if f in e)
        print(f"{e['task']:<11} {e['method']:<6} n={e['n_trials']}  {cells}")
    for x in rep["anova"]:
        print(f"ANOVA {x['task']} {x['metric']}: F {x['F']:.3g} p {x['p']:.3g}")
    for row in rep.get("table1", []):   # seed 002 Table 1's layout, the paper's people in brackets
        cells = "  ".join(f"{m} {row['ours'][m]['mean']:.3g} ({row['ours'][m]['sd']:.2g}) [{row['paper'][m]['mean']:g}]"
                          for m in FSM_METHOD_NAMES if m in row["ours"])
        print(f"Table 1 {row['task']} {row['metric']}: {cells}  lowest {row['lowest']}  "
              f"F {row['ours_F']} [{row['paper_F']}]")
    for row in rep.get("hybrid_all_not_fastest", []):
        print(f"Hybrid_All not fastest: {row['why']}")
    for m, why in rep["skipped"].items():
        print(f"{m} not run: {why}")
    print(f"({LABEL}; {rep['execution']})")
    if a.json:
        write_json(a.json, rep, indent=1)
    if a.plot:
        plot(rep["trials"], a.plot, a.name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
