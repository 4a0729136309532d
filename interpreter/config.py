"""Command-set configuration: robots, safety limits, set selection and the sets themselves.

A file (YAML, documented in docs/interpreter.md) declares its fields once, as the
msgspec Structs below (types and ranges from protocol.schema); protocol.yamlfile
converts it and every problem raises ConfigError as ``file:line: field: problem``.
The checks that span fields (a set's robot exists, a rule's command suits its
robot, gestures are in the vocabulary) follow in the loader functions.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import msgspec
import numpy as np

from protocol.keys import check_id
from protocol.messages import PROCEDURES
from protocol.schema import Float, Int, ListOf, Map, Name, OneOf, Str, Vec
from protocol.vocabulary import Vocabulary, load_vocabulary
from protocol.yamlfile import Where, convert, read

from .clutch import ClutchDoc, ConfirmDoc, Controls, LeaseDoc, controls
from .intent import IntentConfig, check_intent

HERE = Path(__file__).parent
DEFAULT_FILE = HERE / "command_sets" / "biosleeve16.yaml"
RULE_TYPES = ("MM", "VJ", "SP", "PG")
VJ_COMMANDS = ("forward", "backward", "left", "right")
MM_COMMANDS = ("ee", "fingers", "gripper")
FSM_ROLES = tuple(f"G{i}" for i in range(1, 13))
END_EFFECTORS = ("gripper", "dexterous_hand")
# seed 002 §3.3's methods: name -> (translation frame, rotation frame) among {C} camera,
# {B} base, {T} tool; "hybrid" rotation is {C} for a gripper and {T} for a dexterous hand
FSM_METHODS = {
    "Hybrid_All": ("C", "hybrid"),        # the FSM with the hybrid reference frame
    "Hybrid_Discrete": ("C", "hybrid"),   # the hybrid frame, one DOF while held
    "Camera": ("C", "C"),
    "Base": ("B", "B"),
    "Tool": ("T", "T"),
}
ROBOT_KINDS = ("rover", "arm", "hand")
Note = Str(4096)
Pitch = Float(-90.0, 90.0)


class ConfigError(ValueError):
    """A command-set file that cannot be used; the message names file, line and field."""


class _Section(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """A section of the file: its fields as written, with their ranges."""


class Safety(_Section):
    max_decision_age_ms: Float(1.0, 60_000.0) = 250.0  # older than the newest sleeve message by more: ignored
    max_imu_age_ms: Float(1.0, 60_000.0) = 200.0       # arm angles older than the decision by more: lost
    debounce_windows: Int(1, 100) = 3                  # consecutive windows before CS / SP / PG / FSM steps fire
    ttl_ms: Int(1, 600_000) = 500                      # time-to-live stamped on every command
    min_confidence: Float(0.0, 1.0) = 0.0              # below it a decision counts as rest
    lease_renew_ms: Float(10.0, 600_000.0) = 1000.0    # an idle interpreter renews its robot's lease this often


class MimicConfig(_Section):
    """Arm end-effector mimicry (seed 000 §IV-A) with seed 004 §2.4.4 stabilisation."""

    link_length_m: Float(0.01, 10.0) = 0.3              # L, both human links (seed 000: L1 = L2 = L)
    alpha: Float(0.01, 100.0) = 1.0                     # user scale, L~ = alpha * L
    ee_home: Vec(3, -10.0, 10.0) = (0.4, 0.0, 0.3)      # reference target when the arm has not reported a pose
    workspace_min: Vec(3, -10.0, 10.0) = (-0.8, -0.8, 0.0)
    workspace_max: Vec(3, -10.0, 10.0) = (0.8, 0.8, 1.0)
    average_samples: Int(1, 100) = 3                    # seed 004: mean of a 3-sample deque
    min_interval_s: Float(0.0, 10.0) = 0.03             # seed 004: minimum inter-command interval
    deadband_m: Float(0.0, 1.0) = 0.005                 # seed 004 uses 2 degrees on servo angles; here metres


class RobotSettings(_Section):
    """One entry of ``robots``."""

    kind: OneOf(ROBOT_KINDS)
    shoulder: Vec(3, -1e3, 1e3) = (0.0, 0.0, 1.4)       # operator's shoulder in this robot's world frame, m
    yaw_offset_deg: Float(-180.0, 180.0) = 0.0          # forearm yaw (IMU) that points along this world's +x
    ground_z: Float(-1e3, 1e3) = 0.0                    # height of the ground plane for PG goals
    max_range_m: Float(0.01, 1000.0) = 15.0             # PG goal rejected farther (PG goals are within +-1000 m)
    gamma_deg: Float(0.0, 180.0) = 15.0                 # seed 000 eq. 5 threshold angle
    mimic: MimicConfig = MimicConfig()
    note: Note = ""


class RobotConfig(RobotSettings, frozen=True, kw_only=True):
    id: str
    line: int = 0


class _RuleCondition(msgspec.Struct, frozen=True, kw_only=True):
    gesture: Name(64)
    pitch_above: Pitch | None = None          # forearm pitch condition (seed 000 §IV-C), degrees
    pitch_at_or_below: Pitch | None = None


class RuleDoc(_RuleCondition, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """One rule as written."""

    ctype: OneOf(RULE_TYPES) = msgspec.field(name="type")
    pitch_bin: Name(64) | None = None         # a bin named in pitch_bins (seed 000 §III)
    command: Name(64) | None = None
    speed: Vec(2, 0.0, 10.0) | None = None                   # VJ v_min, v_max (m/s or rad/s)
    # MM gripper (1) or fingers (4). A list, not a Vec: msgspec (<= 0.23) crashes on a union of
    # a constrained number and a fixed-length tuple.
    closure: Float(0.0, 1.0) | ListOf(Float(0.0, 1.0), 4, 4) | None = None
    args: Map | None = None
    note: Note = ""


class Rule(_RuleCondition, frozen=True, kw_only=True):
    ctype: str                            # MM, VJ, SP, PG
    command: str                          # VJ direction, SP procedure, PG goal/pick, MM ee/fingers/gripper
    speed: tuple = (0.0, 0.0)             # VJ v_min, v_max (m/s or rad/s)
    closure: tuple = ()                   # MM fingers (4) or gripper (1)
    args: dict = {}
    pitch_bin: int | None = None          # the sleeve's pitch bin (seed 000 §III), an index into pitch_bins
    line: int = 0

    def matches(self, gesture: str, pitch: float | None, pitch_bin: int = -1) -> bool:
        if gesture != self.gesture:
            return False
        if self.pitch_bin is not None and pitch_bin != self.pitch_bin:
            return False
        if self.pitch_above is None and self.pitch_at_or_below is None:
            return True
        if pitch is None:
            return False
        if self.pitch_above is not None and not pitch > self.pitch_above:
            return False
        return self.pitch_at_or_below is None or pitch <= self.pitch_at_or_below


class FsmSettings(_Section):
    """Seed 002 §2.3 FSM teleoperation of an arm: its tunables."""

    end_effector: OneOf(END_EFFECTORS) = "gripper"  # rotation in {C} for a gripper, {T} for a dexterous hand
    method: OneOf(tuple(FSM_METHODS)) = "Hybrid_All"  # seed 002 §3.3: Hybrid_All, Hybrid_Discrete, Camera, Base, Tool
    dp0_m: Float(1e-7, 0.1) = 0.0004                # seed 002 §3.1: 0.02 m/s x 0.02 s
    theta0_rad: Float(1e-7, 0.5) = 0.0016           # seed 002 §3.1: 0.08 rad/s x 0.02 s
    rate_hz: Float(1.0, 1000.0) = 50.0              # the step sizes are per control tick at this rate
    max_steps: Int(1, 100) = 10                     # progressive coarse speed limit per axis
    cue_s: Float(0.0, 10.0) = 0.5                   # vibration on every mode switch (seed 002 §2.3.3)


class FsmDoc(FsmSettings, frozen=True, kw_only=True):
    gestures: dict[OneOf(FSM_ROLES), Name(64)]      # G1..G12 -> gesture name
    R_BC: tuple[Vec(3, -1.0, 1.0), Vec(3, -1.0, 1.0), Vec(3, -1.0, 1.0)] | None = None  # base {B} -> camera {C}


class FsmConfig(FsmSettings, frozen=True, kw_only=True):
    roles: dict                           # gesture name -> G1..G12
    R_BC: np.ndarray = msgspec.field(default_factory=lambda: np.eye(3))


class Channel(_Section):
    channel: Int(0, 255)
    min: Float(0.0)
    max: Float(0.0)


class GraspSettings(_Section):
    """Seed 001 §IV fuzzy grasp from a flexor and an extensor channel of the sleeve's EMG."""

    flexor: Channel
    extensor: Channel
    window_ms: Float(5.0, 5000.0) = 200.0
    step_ms: Float(1.0, 5000.0) = 50.0
    onset: Float(0.0, 10.0) = 3.0          # flexor MAV2, normalised 0..10 (eq. 24), launches the controller
    release: Float(0.0, 10.0) = 3.0        # extensor MAV2, normalised, opens and returns to rest
    follow_arm: bool = False               # arm: also mimic the end effector (seed 001's reflex control)


class GraspConfig(GraspSettings, frozen=True, kw_only=True):
    target: str                            # gripper (arm) or fingers (hand)


class CommandSetDoc(_Section):
    robot: Name()
    rules: ListOf(RuleDoc, 1024) | None = None
    like: Name() | None = None
    fsm: FsmDoc | None = None
    grasp: GraspSettings | None = None
    clutch: ClutchDoc | None = None        # clutch.py: engage / disengage poses
    confirm: ConfirmDoc | None = None      # clutch.py: SP / PG wait for a confirm pose
    lease: LeaseDoc | None = None          # clutch.py: the take-over pose
    note: Note = ""


class Feedback(_Section):
    switch_cue_s: Float(0.0, 60.0) = 0.2           # vibration when the command set changes
    force_full_scale_n: Float(1e-6, 1e6) = 20.0    # grasp force giving full vibration intensity


class PitchBinsConfig(_Section):
    """Seed 000 §III: the sleeve's forearm pitch bins (its --pitch-edges), named for the rules.
    Bin k holds edges[k-1] < pitch <= edges[k]."""

    edges: ListOf(Pitch, 63, 1)
    names: ListOf(Name(64), 64, 2)
    note: Note = ""

    def bin_of(self, pitch: float) -> int:
        return int(np.searchsorted(np.asarray(self.edges, float), pitch, side="left"))


class HeadingConfig(_Section):
    """Heading re-zero: the IMU's yaw drifts (seed 000 §V traced wrong picks to it). Holding
    ``gesture`` for ``hold_windows`` windows while pointing at the selected robot sets the yaw
    bias so that the forearm's yaw points at the robot's reported position."""

    gesture: Name(64) | None = None
    hold_windows: Int(1, 100) = 6
    note: Note = ""


class SelectDoc(_Section):
    gestures: dict[Name(64), Name()]
    min_pitch_deg: Pitch = 60.0                    # seed 000 eq. 6: forearm vertical


class ConfigDoc(_Section):
    vocabulary: Name(4096)
    robots: dict[Name(), RobotSettings]
    select: SelectDoc
    initial_set: Name()
    sets: dict[Name(), CommandSetDoc]
    safety: Safety = Safety()
    feedback: Feedback = Feedback()
    pitch_bins: PitchBinsConfig | None = None
    heading: HeadingConfig = HeadingConfig()
    intent: IntentConfig = IntentConfig()  # intent.py: onset confirmation, gates, latch
    note: Note = ""


@dataclass(frozen=True)
class CommandSet:
    name: str
    robot: str
    rules: tuple = ()
    fsm: FsmConfig | None = None
    grasp: GraspConfig | None = None
    controls: Controls = Controls()      # clutch, confirm, take-over poses (clutch.py)
    line: int = 0

    def rule_for(self, gesture: str, pitch: float | None, pitch_bin: int = -1) -> tuple[int, Rule] | None:
        for i, r in enumerate(self.rules):
            if r.matches(gesture, pitch, pitch_bin):
                return i, r
        return None


@dataclass(frozen=True)
class InterpreterConfig:
    path: str
    vocabulary: Vocabulary
    safety: Safety
    robots: dict                          # id -> RobotConfig
    select_min_pitch_deg: float           # seed 000 eq. 6: forearm vertical
    select: dict                          # gesture -> set name
    sets: dict                            # name -> CommandSet
    initial_set: str
    feedback: Feedback
    pitch_bins: PitchBinsConfig | None = None
    heading: HeadingConfig = HeadingConfig()
    intent: IntentConfig = IntentConfig()

    def with_robot_ids(self, renames: dict[str, str]) -> InterpreterConfig:
        """Map configured robot ids to a deployment's ids (``--robot OLD=NEW``)."""
        for old in renames:
            if old not in self.robots:
                raise ConfigError(f"{self.path}: --robot {old}=...: no robot {old!r} in robots "
                                  f"({', '.join(self.robots)})")
        for old, new in renames.items():
            try:
                check_id(new, f"--robot {old}=")
            except ValueError as e:
                raise ConfigError(str(e)) from None
        ids = [renames.get(k, k) for k in self.robots]
        if len(set(ids)) != len(ids):
            raise ConfigError(f"--robot {renames}: two configured robots would share one id ({', '.join(ids)})")
        robots = {renames.get(k, k): msgspec.structs.replace(r, id=renames.get(k, k)) for k, r in self.robots.items()}
        sets = {n: replace(s, robot=renames.get(s.robot, s.robot)) for n, s in self.sets.items()}
        return replace(self, robots=robots, sets=sets)


def load_config(path: str | Path = DEFAULT_FILE) -> InterpreterConfig:
    raw, where = read(path, "command sets", ConfigError)
    doc = convert(raw, ConfigDoc, where)
    try:
        vocab = load_vocabulary(doc.vocabulary)
    except ValueError as e:
        raise where.error(["vocabulary"], str(e)) from None
    if not doc.robots:
        raise where.error(["robots"], "at least one robot is needed")
    robots = {rid: _robot(rid, r, where.at("robots", rid)) for rid, r in doc.robots.items()}
    if not doc.sets:
        raise where.error(["sets"], "at least one command set is needed")
    bins = _pitch_bins(doc.pitch_bins, where.at("pitch_bins"))
    sets: dict[str, CommandSet] = {}
    for name, d in doc.sets.items():
        sets[name] = _command_set(name, d, vocab, robots, sets, where.at("sets", name), bins)
    select = {}
    for g, name in doc.select.gestures.items():
        _gesture(where.at("select", "gestures"), [g], g, vocab)
        if name not in sets:
            raise where.error(["select", "gestures", g], f"no command set {name!r} (sets: {', '.join(sets)})")
        select[g] = name
    if doc.initial_set not in sets:
        raise where.error(["initial_set"], f"no command set {doc.initial_set!r} (sets: {', '.join(sets)})")
    return InterpreterConfig(
        path=str(path), vocabulary=vocab, safety=doc.safety, robots=robots,
        select_min_pitch_deg=doc.select.min_pitch_deg, select=select,
        sets=sets, initial_set=doc.initial_set, feedback=doc.feedback, pitch_bins=bins,
        intent=check_intent(doc.intent, vocab.names, where.at("intent")),
        heading=_heading(doc.heading, vocab, where.at("heading")),
    )


def _pitch_bins(d: PitchBinsConfig | None, where: Where) -> PitchBinsConfig | None:
    if d is None:
        return None
    e = d.edges
    if any(b <= a for a, b in zip(e, e[1:])) or e[0] <= -90.0 or e[-1] >= 90.0:
        raise where.error(["edges"], "expected increasing degrees inside (-90, 90), as the sleeve's --pitch-edges")
    if len(d.names) != len(e) + 1 or len(set(d.names)) != len(d.names):
        raise where.error(["names"], f"expected {len(e) + 1} different names, one a bin (edges {list(e)})")
    return d


def _heading(d: HeadingConfig, vocab: Vocabulary, where: Where) -> HeadingConfig:
    if d.gesture is not None:
        _gesture(where, ["gesture"], d.gesture, vocab)
        if d.gesture == vocab.rest:
            raise where.error(["gesture"], f"{d.gesture!r} is rest, which maps to nothing")
    return d


def _gesture(where: Where, path: list, name: str, vocab: Vocabulary) -> str:
    """``name`` must be a gesture of the vocabulary; ``path`` is where it was written."""
    if name not in vocab.names:
        raise where.error(path, f"gesture {name!r} is not in vocabulary {vocab.name} ({', '.join(vocab.names)})")
    return name


def _one_of(where: Where, path: list, value: str | None, choices: tuple[str, ...]) -> str:
    if value is None:
        raise where.error(path, f"missing (one of {', '.join(choices)})")
    if value not in choices:
        raise where.error(path, f"{value!r} is not one of {', '.join(choices)}")
    return value


def _robot(rid: str, r: RobotSettings, where: Where) -> RobotConfig:
    try:
        check_id(rid, "robot id")
    except ValueError as e:
        raise where.error([], str(e)) from None
    m = r.mimic
    if any(lo >= hi for lo, hi in zip(m.workspace_min, m.workspace_max)):
        raise where.error(["mimic"], "workspace_min must be below workspace_max on every axis")
    return RobotConfig(**msgspec.structs.asdict(r), id=rid, line=where.line([]) or 0)


def _command_set(name: str, d: CommandSetDoc, vocab: Vocabulary, robots: dict, earlier: dict,
                 where: Where, bins: PitchBinsConfig | None) -> CommandSet:
    rid = d.robot
    if rid not in robots:
        raise where.error(["robot"], f"no robot {rid!r} in robots ({', '.join(robots)})")
    robot = robots[rid]
    rules: tuple = ()
    if d.like is not None:
        base = earlier.get(d.like)
        if base is None:
            raise where.error(["like"], f"no earlier command set {d.like!r} to copy rules from")
        if robots[base.robot].kind != robot.kind:
            raise where.error(["like"], f"set {d.like!r} is for a {robots[base.robot].kind}, "
                                        f"robot {rid} is a {robot.kind}")
        rules = base.rules
    if d.rules is not None:
        rules = tuple(_rule(r, vocab, robot, where.at("rules", i), bins) for i, r in enumerate(d.rules))
    _check_overlaps(rules, where)
    fsm = _fsm(d.fsm, vocab, robot, where.at("fsm")) if d.fsm is not None else None
    grasp = _grasp(d.grasp, robot, where.at("grasp")) if d.grasp is not None else None
    if not rules and fsm is None and grasp is None:
        raise where.error([], "a command set needs rules, like, fsm or grasp")
    ctl = controls(d.clutch, d.confirm, d.lease, vocab.names, vocab.rest, where)
    return CommandSet(name=name, robot=rid, rules=rules, fsm=fsm, grasp=grasp, controls=ctl,
                      line=where.line([]) or 0)


def _rule(d: RuleDoc, vocab: Vocabulary, robot: RobotConfig, where: Where, bins: PitchBinsConfig | None) -> Rule:
    rule = _rule_body(d, vocab, robot, where)
    if d.pitch_bin is None:
        return rule
    if bins is None:
        raise where.error(["pitch_bin"], "no pitch_bins section names the sleeve's bins")
    names = tuple(bins.names)
    return msgspec.structs.replace(rule, pitch_bin=names.index(_one_of(where, ["pitch_bin"], d.pitch_bin, names)))


def _rule_body(d: RuleDoc, vocab: Vocabulary, robot: RobotConfig, where: Where) -> Rule:
    gesture = _gesture(where, ["gesture"], d.gesture, vocab)
    if gesture == vocab.rest:
        raise where.error(["gesture"], f"{gesture!r} is rest, which maps to no command (seed 000 §V)")
    ctype, kind = d.ctype, robot.kind
    rule = {"gesture": gesture, "ctype": ctype, "pitch_above": d.pitch_above,
            "pitch_at_or_below": d.pitch_at_or_below, "line": where.line([]) or 0}
    if ctype == "VJ":
        if kind != "rover":
            raise where.error(["type"], f"VJ drives a rover; robot {robot.id} is a {kind}")
        command = _one_of(where, ["command"], d.command, VJ_COMMANDS)
        if d.speed is None:
            raise where.error(["speed"], "missing ([v_min, v_max])")
        top = 5.0 if command in ("forward", "backward") else 10.0  # RobotCommand: 5 m/s, 10 rad/s
        if d.speed[1] > top:
            raise where.error(["speed", 1], f"{d.speed[1]} out of range [0.0, {top}]")
        if d.speed[0] > d.speed[1]:
            raise where.error(["speed"], "expected [v_min, v_max] with v_min <= v_max")
        return Rule(**rule, command=command, speed=d.speed)
    if ctype == "SP":
        command = _one_of(where, ["command"], d.command, PROCEDURES)
        return Rule(**rule, command=command, args=d.args or {})
    if ctype == "PG":
        if kind == "hand":
            raise where.error(["type"], f"PG needs a rover or an arm; robot {robot.id} is a hand")
        return Rule(**rule, command="goal" if kind == "rover" else "pick")
    command = _one_of(where, ["command"], d.command, MM_COMMANDS)
    want = {"ee": "arm", "gripper": "arm", "fingers": "hand"}[command]
    if kind != want:
        raise where.error(["command"], f"MM {command} needs an {want}; robot {robot.id} is a {kind}")
    closure: tuple = ()
    if command == "fingers":
        if not isinstance(d.closure, list):
            raise where.error(["closure"], "expected 4 closures [f1, f2, f3, f45] in 0..1")
        closure = tuple(d.closure)
    elif command == "gripper":
        if not isinstance(d.closure, float):
            raise where.error(["closure"], "expected one closure in 0..1")
        closure = (d.closure,)
    return Rule(**rule, command=command, closure=closure)


def _check_overlaps(rules: tuple, where: Where) -> None:
    seen: dict[tuple, Rule] = {}
    for r in rules:
        key = (r.gesture, r.pitch_above, r.pitch_at_or_below, r.pitch_bin)
        if key in seen:
            raise where.error([], f"rules on lines {seen[key].line} and {r.line} map {r.gesture!r} "
                                  "under the same pitch condition")
        seen[key] = r


def _fsm(d: FsmDoc, vocab: Vocabulary, robot: RobotConfig, where: Where) -> FsmConfig:
    if robot.kind != "arm":
        raise where.error([], f"the FSM teleoperates an arm; robot {robot.id} is a {robot.kind}")
    roles = {}
    for role in FSM_ROLES:
        if role not in d.gestures:
            raise where.error(["gestures", role], "missing")
        name = _gesture(where, ["gestures", role], d.gestures[role], vocab)
        if name in roles:
            raise where.error(["gestures", role], f"gesture {name!r} already plays {roles[name]}")
        roles[name] = role
    settings = {f: getattr(d, f) for f in FsmSettings.__struct_fields__}
    if d.R_BC is None:
        return FsmConfig(**settings, roles=roles)
    R_BC = np.array(d.R_BC)
    if not np.allclose(R_BC @ R_BC.T, np.eye(3), atol=1e-6) or np.linalg.det(R_BC) < 0:
        raise where.error(["R_BC"], "not a rotation matrix (R R^T = I, det = +1)")
    return FsmConfig(**settings, roles=roles, R_BC=R_BC)


def _grasp(d: GraspSettings, robot: RobotConfig, where: Where) -> GraspConfig:
    if robot.kind not in ("arm", "hand"):
        raise where.error([], f"the fuzzy grasp drives an arm gripper or a hand; robot {robot.id} is a {robot.kind}")
    if d.follow_arm and robot.kind != "arm":
        raise where.error(["follow_arm"], "only an arm can follow the operator's arm")
    for side in ("flexor", "extensor"):
        c = getattr(d, side)
        if c.max <= c.min:
            raise where.error([side, "max"], f"max {c.max} must be above min {c.min} (eq. 24 range)")
    if d.flexor.channel == d.extensor.channel:
        raise where.error(["extensor"], "flexor and extensor must be different channels")
    return GraspConfig(**msgspec.structs.asdict(d), target="gripper" if robot.kind == "arm" else "fingers")
