"""Command-set configuration: robots, safety limits, set selection and the sets themselves.

A file (YAML, documented in docs/interpreter.md) declares its fields once, as the
msgspec Structs below (types and ranges from protocol.schema); protocol.yamlfile
converts it and every problem raises ConfigError as ``file:line: field: problem``.
The checks that span fields (a set's robot exists, a rule's command suits its
robot, gestures are in the vocabulary) follow in the loader functions.
Every rule is checked against the capability table of the robot it commands
(protocol/capabilities.py; robot_kinds.py says where tables come from): the
command it will send must be one the robot accepts, with arguments that fit
its spec. Nothing here branches on a kind's name.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from protocol.capabilities import Command, check_ctype
from protocol.keys import check_id
from protocol.schema import Float, Int, ListOf, Map, Name, OneOf, ProtocolError, Str, Vec
from protocol.vocabulary import Vocabulary, load_vocabulary
from protocol.yamlfile import Where, convert, read

from .clutch import ClutchDoc, ConfirmDoc, Controls, LeaseDoc, controls, pitch_within
from .intent import IntentConfig, check_intent
from .robot_kinds import ConfigError, KnownKinds, load_robot_kinds

HERE = Path(__file__).parent
DEFAULT_FILE = HERE / "command_sets" / "biosleeve16.yaml"
# VJ rule direction -> (the drive argument it sets, its sign)
VJ_DIRECTIONS = {"forward": ("linear", 1.0), "backward": ("linear", -1.0),
                 "left": ("angular", 1.0), "right": ("angular", -1.0)}
VJ_DRIVE = ("VJ", "drive")
MM_EE = ("MM", "ee")
PG_COMMANDS = (("PG", "pick"), ("PG", "goal"))   # the default PG command: the first the robot takes
FSM_COMMANDS = (("FSM", "delta"), ("FSM", "gripper"))
GRASP_TARGETS = {("MM", "fingers"): "fingers", ("MM", "gripper"): "gripper"}  # first the robot takes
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
Note = Str(4096)
Pitch = Float(-90.0, 90.0)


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

    kind: Name(64)                                      # an id; what it can do is its capability table
    shoulder: Vec(3, -1e3, 1e3) = (0.0, 0.0, 1.4)       # operator's shoulder in this robot's world frame, m
    yaw_offset_deg: Float(-180.0, 180.0) = 0.0          # forearm yaw (IMU) that points along this world's +x
    ground_z: Float(-1e3, 1e3) = 0.0                    # height of the ground plane for PG goals
    max_range_m: Float(0.01, 1000.0) = 15.0             # PG goal rejected farther (PG goals are within +-1000 m)
    gamma_deg: Float(0.0, 180.0) = 15.0                 # seed 000 eq. 5 threshold angle
    mimic: MimicConfig = MimicConfig()
    note: Note = ""


class RobotConfig(RobotSettings, frozen=True, kw_only=True):
    id: str
    capabilities: Any = None                            # the kind's Capabilities
    line: int = 0


class _RuleCondition(msgspec.Struct, frozen=True, kw_only=True):
    gesture: Name(64)
    pitch_above: Pitch | None = None          # forearm pitch condition (seed 000 §IV-C), degrees
    pitch_at_or_below: Pitch | None = None


class RuleDoc(_RuleCondition, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """One rule as written."""

    ctype: Name(16) = msgspec.field(name="type")             # VJ, MM, SP, PG or any type the robot takes
    pitch_bin: Name(64) | None = None         # a bin named in pitch_bins (seed 000 §III)
    command: Name(64) | None = None
    speed: Vec(2, 0.0, 10.0) | None = None                   # VJ v_min, v_max (m/s or rad/s)
    # MM gripper (1) or fingers (4). A list, not a Vec: msgspec (<= 0.23) crashes on a union of
    # a constrained number and a fixed-length tuple.
    closure: Float(0.0, 1.0) | ListOf(Float(0.0, 1.0), 4, 4) | None = None
    args: Map | None = None
    # windows the gesture is held before the rule first sends (default: 1 for a continuous
    # command, safety.debounce_windows for the others)
    onset_windows: Int(1, 100) | None = None
    note: Note = ""


class Rule(_RuleCondition, frozen=True, kw_only=True):
    ctype: str                            # the rule's type: VJ, MM, SP, PG, or any the robot takes
    command: str                          # VJ direction, else the name of the command it sends
    speed: tuple = (0.0, 0.0)             # VJ v_min, v_max (m/s or rad/s)
    args: dict = {}                       # fixed args of the command (MM closure, SP options...)
    sends: tuple = ("STOP", "stop")       # the (ctype, name) it sends, in the robot's capabilities
    continuous: bool = False              # sent every window while held (the capability says so)
    pitch_bin: int | None = None          # the sleeve's pitch bin (seed 000 §III), an index into pitch_bins
    onset_windows: int | None = None      # windows held before it first sends (None: the default)
    line: int = 0

    def onset(self, debounce_windows: int) -> int:
        """Windows the gesture must be held before this rule first sends."""
        return self.onset_windows or (1 if self.continuous else debounce_windows)

    def matches(self, gesture: str, pitch: float | None, pitch_bin: int = -1) -> bool:
        return (gesture == self.gesture and (self.pitch_bin is None or pitch_bin == self.pitch_bin)
                and pitch_within(pitch, self.pitch_above, self.pitch_at_or_below))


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
    """Seed 001 §IV fuzzy grasp from a flexor and an extensor channel of the sleeve's filtered EMG.

    The channels and their eq. 24 ranges come from the sleeve's calibration report (its
    ``emg_levels`` of the rest, the ``flexion`` and the ``extension``); ``flexor`` and
    ``extensor`` written here fix them instead, for a sleeve that sends no such report."""

    flexor: Channel | None = None
    extensor: Channel | None = None
    flexion: Name(64) = "fist"             # the calibration gesture that finds the flexor (FDS)
    extension: Name(64) = "wrist_extension"  # ... and the extensor (EDC)
    window_ms: Float(5.0, 5000.0) = 200.0
    step_ms: Float(1.0, 5000.0) = 50.0
    onset: Float(0.0, 10.0) = 3.0          # flexor MAV2, normalised 0..10 (eq. 24), launches the controller
    release: Float(0.0, 10.0) = 3.0        # extensor MAV2, normalised, opens and returns to rest
    follow_arm: bool = False               # arm: also mimic the end effector (seed 001's reflex control)


class GraspConfig(GraspSettings, frozen=True, kw_only=True):
    target: str                            # gripper or fingers: the MM command the robot takes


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
    robot_kinds: ListOf(Name(4096), 64) = []       # capability table files (paths from this file)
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
    kinds: KnownKinds                     # the capability tables the file was checked against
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


def load_config(path: str | Path = DEFAULT_FILE, kinds: KnownKinds | None = None) -> InterpreterConfig:
    """``kinds``: capability tables given from outside (``--robot-kinds FILE``, robots'
    status); they win over the file's ``robot_kinds`` and the shipped known kinds."""
    raw, where = read(path, "command sets", ConfigError)
    doc = convert(raw, ConfigDoc, where)
    known = load_robot_kinds(doc.robot_kinds, Path(path).parent, where.at("robot_kinds")).merged(kinds)
    try:
        vocab = load_vocabulary(doc.vocabulary)
    except ValueError as e:
        raise where.error(["vocabulary"], str(e)) from None
    if not doc.robots:
        raise where.error(["robots"], "at least one robot is needed")
    robots = {rid: _robot(rid, r, known, where.at("robots", rid)) for rid, r in doc.robots.items()}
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
        path=str(path), kinds=known, vocabulary=vocab, safety=doc.safety, robots=robots,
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


def _required(where: Where, path: list, value: str | None, what: str) -> str:
    if value is None:
        raise where.error(path, f"missing ({what})")
    return value


def _one_of(where: Where, path: list, value: str | None, choices: tuple[str, ...]) -> str:
    if value is None:
        raise where.error(path, f"missing (one of {', '.join(choices)})")
    if value not in choices:
        raise where.error(path, f"{value!r} is not one of {', '.join(choices)}")
    return value


def _robot(rid: str, r: RobotSettings, known: KnownKinds, where: Where) -> RobotConfig:
    try:
        check_id(rid, "robot id")
    except ValueError as e:
        raise where.error([], str(e)) from None
    try:
        check_id(r.kind, "robot kind")
    except ValueError as e:
        raise where.error(["kind"], str(e)) from None
    caps = known.get(r.kind)
    if caps is None:
        raise where.error(["kind"], known.missing(r.kind))
    m = r.mimic
    if any(lo >= hi for lo, hi in zip(m.workspace_min, m.workspace_max)):
        raise where.error(["mimic"], "workspace_min must be below workspace_max on every axis")
    return RobotConfig(**msgspec.structs.asdict(r), id=rid, capabilities=caps, line=where.line([]) or 0)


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
        for r in base.rules:
            if r.sends not in robot.capabilities:
                raise where.error(["like"], f"set {d.like!r} has a rule (line {r.line}) sending "
                                            f"{' '.join(r.sends)}, which robot {rid} (kind {robot.kind}) "
                                            "does not take")
        rules = base.rules
    if d.rules is not None:
        rules = tuple(_rule(r, vocab, robot, where.at("rules", i), bins) for i, r in enumerate(d.rules))
    _check_overlaps(rules, where)
    fsm = _fsm(d.fsm, vocab, robot, where.at("fsm")) if d.fsm is not None else None
    grasp = _grasp(d.grasp, robot, vocab, where.at("grasp")) if d.grasp is not None else None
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
    try:
        check_ctype(d.ctype)
    except ValueError as e:
        raise where.error(["type"], str(e)) from None
    rule = {"gesture": gesture, "ctype": d.ctype, "pitch_above": d.pitch_above,
            "pitch_at_or_below": d.pitch_at_or_below, "onset_windows": d.onset_windows, "line": where.line([]) or 0}
    return RULE_KINDS.get(d.ctype, _fixed_rule)(d, rule, robot, where)


def _takes(robot: RobotConfig, where: Where, path: list, key: tuple[str, str], why: str = "") -> Command:
    """The robot's declared command, or an error at ``path`` saying what it takes instead."""
    c = robot.capabilities.get(*key)
    if c is None:
        raise where.error(path, f"{why}robot {robot.id} (kind {robot.kind}) takes no {' '.join(key)} command; "
                                f"it takes {robot.capabilities.summary()}")
    return c


def _vj_rule(d: RuleDoc, rule: dict, robot: RobotConfig, where: Where) -> Rule:
    """VJ: a direction, speeds [v_min, v_max] set by force (seed 000 eq. 1); sends VJ drive."""
    drive = _takes(robot, where, ["type"], VJ_DRIVE, "VJ rules send VJ drive: ")
    command = _one_of(where, ["command"], d.command, tuple(VJ_DIRECTIONS))
    if d.speed is None:
        raise where.error(["speed"], "missing ([v_min, v_max])")
    which = VJ_DIRECTIONS[command][0]
    top = drive.args[which].max if which in drive.args else 0.0   # the drive's own range
    if d.speed[1] > top:
        raise where.error(["speed", 1], f"{d.speed[1]} out of range [0.0, {top}]")
    if d.speed[0] > d.speed[1]:
        raise where.error(["speed"], "expected [v_min, v_max] with v_min <= v_max")
    return Rule(**rule, command=command, speed=d.speed, sends=VJ_DRIVE, continuous=drive.continuous)


def _pg_rule(d: RuleDoc, rule: dict, robot: RobotConfig, where: Where) -> Rule:
    """PG: point to an object or a goal on the ground (seed 000 §IV-D); the robot's
    capabilities say which unless ``command`` does."""
    if d.command is not None:
        key = ("PG", d.command)
        if key not in PG_COMMANDS:
            raise where.error(["command"], f"{d.command!r} is not one of {', '.join(k[1] for k in PG_COMMANDS)}")
        _takes(robot, where, ["command"], key)
    else:
        key = next((k for k in PG_COMMANDS if k in robot.capabilities), None)
        if key is None:
            raise where.error(["type"], f"PG sends PG pick or PG goal; robot {robot.id} (kind {robot.kind}) "
                                        f"takes neither (it takes {robot.capabilities.summary()})")
    return Rule(**rule, command=key[1], sends=key)


def _fixed_rule(d: RuleDoc, rule: dict, robot: RobotConfig, where: Where) -> Rule:
    """Any other rule sends (type, command) with the rule's fixed args (MM ``closure`` is
    shorthand for args.closure); continuous commands go out every window while held."""
    key = (d.ctype, _required(where, ["command"], d.command, "the command to send"))
    c = _takes(robot, where, ["command"], key)
    args, path = dict(d.args or {}), ["args"]
    if d.closure is not None:
        args["closure"], path = d.closure, ["closure"]
    if key != MM_EE:  # MM ee's position comes from the arm angles
        try:
            args = c.check_args(args, "args")
        except ProtocolError as e:
            raise where.error(path, str(e)) from None
    return Rule(**rule, command=key[1], args=args, sends=key, continuous=c.continuous)


# rule type -> how its rule is read; every other type is a command with fixed args
RULE_KINDS = {"VJ": _vj_rule, "PG": _pg_rule}


def _check_overlaps(rules: tuple, where: Where) -> None:
    seen: dict[tuple, Rule] = {}
    for r in rules:
        key = (r.gesture, r.pitch_above, r.pitch_at_or_below, r.pitch_bin)
        if key in seen:
            raise where.error([], f"rules on lines {seen[key].line} and {r.line} map {r.gesture!r} "
                                  "under the same pitch condition")
        seen[key] = r


def _fsm(d: FsmDoc, vocab: Vocabulary, robot: RobotConfig, where: Where) -> FsmConfig:
    for key in FSM_COMMANDS:
        _takes(robot, where, [], key, "the FSM (seed 002) sends FSM delta and FSM gripper: ")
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


def check_channels(flexor: Channel, extensor: Channel, where: Where | None = None) -> None:
    """Eq. 24 needs max above min on each channel, and the two must differ."""
    problems = [([side, "max"], f"max {c.max} must be above min {c.min} (eq. 24 range)")
                for side, c in (("flexor", flexor), ("extensor", extensor)) if c.max <= c.min]
    if flexor.channel == extensor.channel:
        problems.append((["extensor"], "flexor and extensor must be different channels"))
    if problems:
        path, why = problems[0]
        raise where.error(path, why) if where is not None else ValueError(f"grasp {'.'.join(path)}: {why}")


def _grasp(d: GraspSettings, robot: RobotConfig, vocab: Vocabulary, where: Where) -> GraspConfig:
    target = next((t for k, t in GRASP_TARGETS.items() if k in robot.capabilities), None)
    if target is None:
        raise where.error([], f"the fuzzy grasp sends MM fingers or MM gripper; robot {robot.id} "
                              f"(kind {robot.kind}) takes neither (it takes {robot.capabilities.summary()})")
    if d.follow_arm:
        _takes(robot, where, ["follow_arm"], MM_EE, "following the operator's arm sends MM ee: ")
    for side in ("flexion", "extension"):
        _gesture(where, [side], getattr(d, side), vocab)
    if (d.flexor is None) != (d.extensor is None):
        raise where.error(["flexor" if d.flexor is None else "extensor"],
                          "fixed channels need both flexor and extensor (or neither: the sleeve's calibration sets them)")
    if d.flexor is not None:
        check_channels(d.flexor, d.extensor, where)
    return GraspConfig(**msgspec.structs.asdict(d), target=target)
