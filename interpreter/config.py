"""Command-set configuration: robots, safety limits, set selection and the sets themselves.

A file (YAML, documented in docs/interpreter.md) is parsed into frozen
dataclasses; every problem raises ConfigError naming file, line and field.
Every rule is checked against the capability table of the robot it commands
(protocol/capabilities.py; robot_kinds.py says where tables come from): the
command it will send must be one the robot accepts, with arguments that fit
its spec. Nothing here branches on a kind's name.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from protocol.capabilities import Capabilities, Command, check_ctype
from protocol.keys import check_id
from protocol.schema import ProtocolError
from protocol.vocabulary import Vocabulary, load_vocabulary

from .robot_kinds import KnownKinds, load_robot_kinds
from .yamlnode import ConfigError, Node, load_yaml

HERE = Path(__file__).parent
DEFAULT_FILE = HERE / "command_sets" / "biosleeve16.yaml"
# VJ rule direction -> (the drive argument it sets, its sign)
VJ_DIRECTIONS = {"forward": ("linear", 1.0), "backward": ("linear", -1.0),
                 "left": ("angular", 1.0), "right": ("angular", -1.0)}
VJ_DRIVE, VJ_STOP = ("VJ", "drive"), ("VJ", "stop")
MM_EE = ("MM", "ee")
PG_COMMANDS = (("PG", "pick"), ("PG", "goal"))   # the default PG command: the first the robot takes
FSM_COMMANDS = (("FSM", "delta"), ("FSM", "gripper"))
GRASP_TARGETS = {("MM", "fingers"): "fingers", ("MM", "gripper"): "gripper"}  # first the robot takes
FSM_ROLES = tuple(f"G{i}" for i in range(1, 13))
END_EFFECTORS = ("gripper", "dexterous_hand")


@dataclass(frozen=True)
class Safety:
    max_decision_age_ms: float = 250.0   # older than the newest sleeve message by more: ignored
    max_imu_age_ms: float = 200.0        # arm angles older than the decision by more: lost
    debounce_windows: int = 3            # consecutive windows before CS / SP / PG / FSM steps fire
    ttl_ms: int = 500                    # time-to-live stamped on every command
    min_confidence: float = 0.0          # below it a decision counts as rest


@dataclass(frozen=True)
class MimicConfig:
    """Arm end-effector mimicry (seed 000 §IV-A) with seed 004 §2.4.4 stabilisation."""

    link_length_m: float = 0.3           # L, both human links (seed 000: L1 = L2 = L)
    alpha: float = 1.0                   # user scale, L~ = alpha * L
    ee_home: tuple = (0.4, 0.0, 0.3)     # reference target when the arm has not reported a pose
    workspace_min: tuple = (-0.8, -0.8, 0.0)
    workspace_max: tuple = (0.8, 0.8, 1.0)
    average_samples: int = 3             # seed 004: mean of a 3-sample deque
    min_interval_s: float = 0.03         # seed 004: minimum inter-command interval
    deadband_m: float = 0.005            # seed 004 uses 2 degrees on servo angles; here metres of target


@dataclass(frozen=True)
class RobotConfig:
    id: str
    kind: str                            # an id; what it can do is its capability table
    capabilities: Capabilities
    shoulder: tuple = (0.0, 0.0, 1.4)    # operator's shoulder in this robot's world frame, m
    yaw_offset_deg: float = 0.0          # forearm yaw (IMU) that points along this world's +x
    ground_z: float = 0.0                # height of the ground plane for PG goals
    max_range_m: float = 15.0            # PG goal rejected farther than this from the shoulder
    gamma_deg: float = 15.0              # seed 000 eq. 5 threshold angle
    mimic: MimicConfig = field(default_factory=MimicConfig)
    line: int = 0


@dataclass(frozen=True)
class Rule:
    gesture: str
    ctype: str                            # the rule's type: VJ, MM, SP, PG, or any the robot takes
    command: str                          # VJ direction, else the name of the command it sends
    pitch_above: float | None = None      # forearm pitch condition (seed 000 §IV-C), degrees
    pitch_at_or_below: float | None = None
    speed: tuple = (0.0, 0.0)             # VJ v_min, v_max (m/s or rad/s)
    args: dict = field(default_factory=dict)  # fixed args of the command (MM closure, SP options...)
    sends: tuple = ("STOP", "stop")       # the (ctype, name) it sends, in the robot's capabilities
    continuous: bool = False              # sent every window while held (the capability says so)
    line: int = 0

    def matches(self, gesture: str, pitch: float | None) -> bool:
        if gesture != self.gesture:
            return False
        if self.pitch_above is None and self.pitch_at_or_below is None:
            return True
        if pitch is None:
            return False
        if self.pitch_above is not None and not pitch > self.pitch_above:
            return False
        return self.pitch_at_or_below is None or pitch <= self.pitch_at_or_below


@dataclass(frozen=True)
class FsmConfig:
    """Seed 002 §2.3 FSM teleoperation of an arm."""

    roles: dict                           # gesture name -> G1..G12
    R_BC: np.ndarray = field(default_factory=lambda: np.eye(3))  # base {B} -> camera {C}
    end_effector: str = "gripper"         # rotation in {C} for a gripper, {T} for a dexterous hand
    dp0_m: float = 0.0004                 # seed 002 §3.1: 0.02 m/s x 0.02 s
    theta0_rad: float = 0.0016            # seed 002 §3.1: 0.08 rad/s x 0.02 s
    rate_hz: float = 50.0                 # the step sizes are per control tick at this rate
    max_steps: int = 10                   # progressive coarse speed limit per axis
    cue_s: float = 0.5                    # vibration on every mode switch (seed 002 §2.3.3)


@dataclass(frozen=True)
class Channel:
    channel: int
    min: float
    max: float


@dataclass(frozen=True)
class GraspConfig:
    """Seed 001 §IV fuzzy grasp from a flexor and an extensor channel of the sleeve's EMG."""

    target: str                           # gripper (arm) or fingers (hand)
    flexor: Channel
    extensor: Channel
    window_ms: float = 200.0
    step_ms: float = 50.0
    onset: float = 3.0                    # flexor MAV2, normalised 0..10 (eq. 24), launches the controller
    release: float = 3.0                  # extensor MAV2, normalised, opens and returns to rest
    follow_arm: bool = False              # arm: also mimic the end effector (seed 001's reflex control)


@dataclass(frozen=True)
class CommandSet:
    name: str
    robot: str
    rules: tuple = ()
    fsm: FsmConfig | None = None
    grasp: GraspConfig | None = None
    line: int = 0

    def rule_for(self, gesture: str, pitch: float | None) -> tuple[int, Rule] | None:
        for i, r in enumerate(self.rules):
            if r.matches(gesture, pitch):
                return i, r
        return None


@dataclass(frozen=True)
class Feedback:
    switch_cue_s: float = 0.2             # vibration when the command set changes
    force_full_scale_n: float = 20.0      # grasp force giving full vibration intensity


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

    def with_robot_ids(self, renames: dict[str, str]) -> "InterpreterConfig":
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
        robots = {renames.get(k, k): replace(r, id=renames.get(k, k)) for k, r in self.robots.items()}
        sets = {n: replace(s, robot=renames.get(s.robot, s.robot)) for n, s in self.sets.items()}
        return replace(self, robots=robots, sets=sets)


def load_config(path: str | Path = DEFAULT_FILE, kinds: KnownKinds | None = None) -> InterpreterConfig:
    """``kinds``: capability tables given from outside (``--robot-kinds FILE``, robots'
    status); they win over the file's ``robot_kinds`` and the shipped known kinds."""
    root = load_yaml(path).mapping(("vocabulary", "safety", "robots", "select", "initial_set",
                                    "sets", "feedback", "robot_kinds", "note"))
    vnode = root.req("vocabulary")
    try:
        vocab = load_vocabulary(vnode.string())
    except ValueError as e:
        raise vnode.error(str(e)) from None
    known = load_robot_kinds(root.opt("robot_kinds"), Path(path).parent).merged(kinds)
    robots = {k: _robot(k, n, known) for k, n in root.req("robots").items()}
    if not robots:
        raise root.child("robots").error("at least one robot is needed")
    sets: dict[str, CommandSet] = {}
    snode = root.req("sets").mapping()
    for name, n in snode.items():
        sets[name] = _command_set(name, n, vocab, robots, sets)
    if not sets:
        raise snode.error("at least one command set is needed")
    sel = root.req("select").mapping(("min_pitch_deg", "gestures"))
    select = {}
    for g, n in sel.req("gestures").items():
        _gesture(n, g, vocab)
        name = n.string()
        if name not in sets:
            raise n.error(f"no command set {name!r} (sets: {', '.join(sets)})")
        select[g] = name
    initial = root.req("initial_set")
    if initial.string() not in sets:
        raise initial.error(f"no command set {initial.raw!r} (sets: {', '.join(sets)})")
    return InterpreterConfig(
        path=str(path), kinds=known, vocabulary=vocab, safety=_safety(root.opt("safety")), robots=robots,
        select_min_pitch_deg=_num(sel, "min_pitch_deg", 60.0, -90.0, 90.0), select=select,
        sets=sets, initial_set=initial.raw, feedback=_feedback(root.opt("feedback")),
    )


def _num(n: Node, key: str, default: float, lo: float, hi: float) -> float:
    c = n.opt(key)
    return default if c is None else c.number(lo, hi)


def _int(n: Node, key: str, default: int, lo: int, hi: int) -> int:
    c = n.opt(key)
    return default if c is None else c.integer(lo, hi)


def _vec(n: Node, key: str, default: tuple, size: int, lo: float = -1e3, hi: float = 1e3) -> tuple:
    c = n.opt(key)
    return default if c is None else c.vec(size, lo, hi)


def _gesture(node: Node, name: object, vocab: Vocabulary) -> str:
    """``name`` must be a gesture of the vocabulary; ``node`` is where it was written."""
    if not isinstance(name, str) or name not in vocab.names:
        raise node.error(f"gesture {name!r} is not in vocabulary {vocab.name} ({', '.join(vocab.names)})")
    return name


def _safety(n: Node | None) -> Safety:
    if n is None:
        return Safety()
    n.mapping(("max_decision_age_ms", "max_imu_age_ms", "debounce_windows", "ttl_ms", "min_confidence"))
    d = Safety()
    return Safety(
        max_decision_age_ms=_num(n, "max_decision_age_ms", d.max_decision_age_ms, 1.0, 60_000.0),
        max_imu_age_ms=_num(n, "max_imu_age_ms", d.max_imu_age_ms, 1.0, 60_000.0),
        debounce_windows=_int(n, "debounce_windows", d.debounce_windows, 1, 100),
        ttl_ms=_int(n, "ttl_ms", d.ttl_ms, 1, 600_000),
        min_confidence=_num(n, "min_confidence", d.min_confidence, 0.0, 1.0),
    )


def _feedback(n: Node | None) -> Feedback:
    if n is None:
        return Feedback()
    n.mapping(("switch_cue_s", "force_full_scale_n"))
    d = Feedback()
    return Feedback(switch_cue_s=_num(n, "switch_cue_s", d.switch_cue_s, 0.0, 60.0),
                    force_full_scale_n=_num(n, "force_full_scale_n", d.force_full_scale_n, 1e-6, 1e6))


def _robot(rid: str, n: Node, known: KnownKinds) -> RobotConfig:
    n.mapping(("kind", "shoulder", "yaw_offset_deg", "ground_z", "max_range_m", "gamma_deg", "mimic", "note"))
    try:
        check_id(rid, "robot id")
    except ValueError as e:
        raise n.error(str(e)) from None
    knode = n.req("kind")
    try:
        kind = check_id(knode.string(), "robot kind")
    except ValueError as e:
        raise knode.error(str(e)) from None
    caps = known.get(kind)
    if caps is None:
        raise knode.error(known.missing(kind))
    d = RobotConfig(rid, kind, caps)
    return RobotConfig(
        id=rid, kind=kind, capabilities=caps,
        shoulder=_vec(n, "shoulder", d.shoulder, 3),
        yaw_offset_deg=_num(n, "yaw_offset_deg", d.yaw_offset_deg, -180.0, 180.0),
        ground_z=_num(n, "ground_z", d.ground_z, -1e3, 1e3),
        max_range_m=_num(n, "max_range_m", d.max_range_m, 0.01, 1000.0),  # PG goals are within +-1000 m
        gamma_deg=_num(n, "gamma_deg", d.gamma_deg, 0.0, 180.0),
        mimic=_mimic(n.opt("mimic")), line=n.line,
    )


def _mimic(n: Node | None) -> MimicConfig:
    d = MimicConfig()
    if n is None:
        return d
    n.mapping(("link_length_m", "alpha", "ee_home", "workspace_min", "workspace_max",
               "average_samples", "min_interval_s", "deadband_m"))
    m = MimicConfig(
        link_length_m=_num(n, "link_length_m", d.link_length_m, 0.01, 10.0),
        alpha=_num(n, "alpha", d.alpha, 0.01, 100.0),
        ee_home=_vec(n, "ee_home", d.ee_home, 3, -10.0, 10.0),
        workspace_min=_vec(n, "workspace_min", d.workspace_min, 3, -10.0, 10.0),
        workspace_max=_vec(n, "workspace_max", d.workspace_max, 3, -10.0, 10.0),
        average_samples=_int(n, "average_samples", d.average_samples, 1, 100),
        min_interval_s=_num(n, "min_interval_s", d.min_interval_s, 0.0, 10.0),
        deadband_m=_num(n, "deadband_m", d.deadband_m, 0.0, 1.0),
    )
    if any(lo >= hi for lo, hi in zip(m.workspace_min, m.workspace_max)):
        raise n.error("workspace_min must be below workspace_max on every axis")
    return m


def _command_set(name: str, n: Node, vocab: Vocabulary, robots: dict, earlier: dict) -> CommandSet:
    n.mapping(("robot", "rules", "like", "fsm", "grasp", "note"))
    rnode = n.req("robot")
    rid = rnode.string()
    if rid not in robots:
        raise rnode.error(f"no robot {rid!r} in robots ({', '.join(robots)})")
    robot = robots[rid]
    rules: tuple = ()
    if n.opt("like") is not None:
        like = n.child("like")
        base = earlier.get(like.string())
        if base is None:
            raise like.error(f"no earlier command set {like.raw!r} to copy rules from")
        for r in base.rules:
            if r.sends not in robot.capabilities:
                raise like.error(f"set {like.raw!r} has a rule (line {r.line}) sending {' '.join(r.sends)}, "
                                 f"which robot {rid} (kind {robot.kind}) does not take")
        rules = base.rules
    if n.opt("rules") is not None:
        rules = tuple(_rule(r, vocab, robot) for r in n.child("rules").seq())
    _check_overlaps(rules, n)
    fsm = _fsm(n.child("fsm"), vocab, robot) if n.opt("fsm") is not None else None
    grasp = _grasp(n.child("grasp"), robot) if n.opt("grasp") is not None else None
    if not rules and fsm is None and grasp is None:
        raise n.error("a command set needs rules, like, fsm or grasp")
    return CommandSet(name=name, robot=rid, rules=rules, fsm=fsm, grasp=grasp, line=n.line)


def _rule(n: Node, vocab: Vocabulary, robot: RobotConfig) -> Rule:
    n.mapping(("gesture", "type", "command", "pitch_above", "pitch_at_or_below", "speed",
               "closure", "args", "note"))
    gesture = _gesture(n.req("gesture"), n.req("gesture").raw, vocab)
    if gesture == vocab.rest:
        raise n.child("gesture").error(f"{gesture!r} is rest, which maps to no command (seed 000 §V)")
    tnode = n.req("type")
    try:
        ctype = check_ctype(tnode.string())
    except ValueError as e:
        raise tnode.error(str(e)) from None
    base = Rule(gesture, ctype, "", _num(n, "pitch_above", None, -90.0, 90.0),
                _num(n, "pitch_at_or_below", None, -90.0, 90.0), line=n.line)
    return RULE_KINDS.get(ctype, _fixed_rule)(n, base, robot)


def _takes(robot: RobotConfig, node: Node, key: tuple[str, str], why: str = "") -> Command:
    """The robot's declared command, or an error at ``node`` saying what it takes instead."""
    c = robot.capabilities.get(*key)
    if c is None:
        raise node.error(f"{why}robot {robot.id} (kind {robot.kind}) takes no {' '.join(key)} command; "
                         f"it takes {robot.capabilities.summary()}")
    return c


def _check_args(c: Command, args: dict, node: Node) -> dict:
    try:
        return c.check_args(args, "args")
    except ProtocolError as e:
        raise node.error(str(e)) from None


def _vj_rule(n: Node, rule: Rule, robot: RobotConfig) -> Rule:
    """VJ: a direction, speeds [v_min, v_max] set by force (seed 000 eq. 1); sends VJ drive."""
    drive = _takes(robot, n.child("type"), VJ_DRIVE, "VJ rules send VJ drive: ")
    command = n.req("command").string(tuple(VJ_DIRECTIONS))
    which = VJ_DIRECTIONS[command][0]
    limit = drive.args[which].max if which in drive.args else 0.0
    speed = n.req("speed").vec(2, 0.0, limit)
    if speed[0] > speed[1]:
        raise n.child("speed").error("expected [v_min, v_max] with v_min <= v_max")
    return replace(rule, command=command, speed=speed, sends=VJ_DRIVE, continuous=drive.continuous)


def _pg_rule(n: Node, rule: Rule, robot: RobotConfig) -> Rule:
    """PG: point to a goal on the ground or to an object (seed 000 §IV-D); the robot's
    capabilities say which unless ``command`` does."""
    if n.opt("command") is not None:
        key = ("PG", n.child("command").string())
        _takes(robot, n.child("command"), key)
    else:
        key = next((k for k in PG_COMMANDS if k in robot.capabilities), None)
        if key is None:
            raise n.child("type").error(f"PG sends PG pick or PG goal; robot {robot.id} (kind {robot.kind}) "
                                        f"takes neither (it takes {robot.capabilities.summary()})")
    if key not in PG_COMMANDS:
        raise n.child("command").error(f"PG points to a goal or an object: command is one of "
                                       f"{', '.join(k[1] for k in PG_COMMANDS)}")
    return replace(rule, command=key[1], sends=key)


def _fixed_rule(n: Node, rule: Rule, robot: RobotConfig) -> Rule:
    """Any other rule sends (type, command) with the rule's fixed args (MM ``closure`` is
    shorthand for args.closure); continuous commands go out every window while held."""
    cnode = n.req("command")
    key = (rule.ctype, cnode.string())
    c = _takes(robot, cnode, key)
    args = n.child("args").mapping().plain() if n.opt("args") is not None else {}
    where = n.child("args") if n.opt("args") is not None else n
    if n.opt("closure") is not None:
        args["closure"] = n.child("closure").plain()
        where = n.child("closure")
    if key != MM_EE:
        args = _check_args(c, args, where)  # MM ee's position comes from the arm angles
    return replace(rule, command=key[1], args=args, sends=key, continuous=c.continuous)


# rule type -> how its rule is read; every other type is a command with fixed args
RULE_KINDS = {"VJ": _vj_rule, "PG": _pg_rule}


def _check_overlaps(rules: tuple, n: Node) -> None:
    seen: dict[tuple, Rule] = {}
    for r in rules:
        key = (r.gesture, r.pitch_above, r.pitch_at_or_below)
        if key in seen:
            raise n.error(f"rules on lines {seen[key].line} and {r.line} map {r.gesture!r} "
                          "under the same pitch condition")
        seen[key] = r


def _fsm(n: Node, vocab: Vocabulary, robot: RobotConfig) -> FsmConfig:
    n.mapping(("gestures", "R_BC", "end_effector", "dp0_m", "theta0_rad", "rate_hz", "max_steps", "cue_s"))
    for key in FSM_COMMANDS:
        _takes(robot, n, key, "the FSM (seed 002) sends FSM delta and FSM gripper: ")
    g = n.req("gestures").mapping(FSM_ROLES)
    roles = {}
    for role in FSM_ROLES:
        name = _gesture(g.req(role), g.req(role).raw, vocab)
        if name in roles:
            raise g.child(role).error(f"gesture {name!r} already plays {roles[name]}")
        roles[name] = role
    d = FsmConfig(roles)
    R_BC = d.R_BC
    if n.opt("R_BC") is not None:
        rows = n.child("R_BC").seq()
        if len(rows) != 3:
            raise n.child("R_BC").error("expected 3 rows of 3 numbers")
        R_BC = np.array([r.vec(3, -1.0, 1.0) for r in rows])
        if not np.allclose(R_BC @ R_BC.T, np.eye(3), atol=1e-6) or np.linalg.det(R_BC) < 0:
            raise n.child("R_BC").error("not a rotation matrix (R R^T = I, det = +1)")
    end = n.child("end_effector").string(END_EFFECTORS) if n.opt("end_effector") is not None else d.end_effector
    return FsmConfig(
        roles=roles, R_BC=R_BC, end_effector=end,
        dp0_m=_num(n, "dp0_m", d.dp0_m, 1e-7, 0.1), theta0_rad=_num(n, "theta0_rad", d.theta0_rad, 1e-7, 0.5),
        rate_hz=_num(n, "rate_hz", d.rate_hz, 1.0, 1000.0), max_steps=_int(n, "max_steps", d.max_steps, 1, 100),
        cue_s=_num(n, "cue_s", d.cue_s, 0.0, 10.0),
    )


def _grasp(n: Node, robot: RobotConfig) -> GraspConfig:
    n.mapping(("flexor", "extensor", "window_ms", "step_ms", "onset", "release", "follow_arm"))
    target = next((t for k, t in GRASP_TARGETS.items() if k in robot.capabilities), None)
    if target is None:
        raise n.error(f"the fuzzy grasp sends MM fingers or MM gripper; robot {robot.id} (kind {robot.kind}) "
                      f"takes neither (it takes {robot.capabilities.summary()})")
    d = GraspConfig("gripper", Channel(0, 0.0, 1.0), Channel(1, 0.0, 1.0))
    follow = n.child("follow_arm").boolean() if n.opt("follow_arm") is not None else False
    if follow:
        _takes(robot, n.child("follow_arm"), MM_EE, "following the operator's arm sends MM ee: ")
    g = GraspConfig(
        target=target,
        flexor=_channel(n.req("flexor")), extensor=_channel(n.req("extensor")),
        window_ms=_num(n, "window_ms", d.window_ms, 5.0, 5000.0), step_ms=_num(n, "step_ms", d.step_ms, 1.0, 5000.0),
        onset=_num(n, "onset", d.onset, 0.0, 10.0), release=_num(n, "release", d.release, 0.0, 10.0),
        follow_arm=follow,
    )
    if g.flexor.channel == g.extensor.channel:
        raise n.child("extensor").error("flexor and extensor must be different channels")
    return g


def _channel(n: Node) -> Channel:
    n.mapping(("channel", "min", "max"))
    c = Channel(n.req("channel").integer(0, 255), n.req("min").number(0.0), n.req("max").number(0.0))
    if c.max <= c.min:
        raise n.child("max").error(f"max {c.max} must be above min {c.min} (eq. 24 range)")
    return c
