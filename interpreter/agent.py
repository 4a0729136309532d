"""`sleevelink interpreter`: the Zenoh shell around the pure Interpreter core.

Subscribes to one sleeve's gesture and imu streams (and emg when a command
set uses the fuzzy grasp) and to the perception, events and state of the
configured robots; publishes robot commands inside the subscriber callback
(express publishers: decision-to-actuation latency), the interpreter state on
every change and at --state-hz, and operator feedback.
"""

from __future__ import annotations

import json
import sys
import time
from collections import deque
from dataclasses import replace

from protocol.keys import Keys, check_id
from protocol.messages import EmgBlock, GestureDecision, ImuSample, Message, Perception, RobotEvent, RobotState
from protocol.yamlfile import read
from runtime.agent import Agent
from runtime.service import open_agent, service_parser
from runtime.stats import percentiles

from .config import DEFAULT_FILE, ConfigError, InterpreterConfig, load_config
from .core import Interpreter
from .robot_kinds import KnownKinds, from_status, load_file


class InterpreterShell:
    def __init__(self, agent: Agent, core: Interpreter):
        self.agent = agent
        self.core = core
        self.handle_us: deque[float] = deque(maxlen=2000)  # step + publish time of each decision
        keys = agent.keys
        cfg = core.cfg
        self.cmd_pub = {rid: agent.publisher(keys.robot_cmd(rid)) for rid in cfg.robots}
        self.feedback_pub = agent.publisher(keys.sleeve_feedback(core.sleeve))
        self.state_pub = agent.publisher(keys.interpreter_state(agent.id))
        sleeve = core.sleeve
        agent.subscribe(keys.sleeve_gesture(sleeve), GestureDecision, self.on_message)
        agent.subscribe(keys.sleeve_imu(sleeve), ImuSample, self.on_message)
        if any(s.grasp is not None for s in cfg.sets.values()):
            # the gesture message carries no EMG; seed 001's grasp reads the filtered stream,
            # decoded only while a grasp set is selected: 200 blocks/s otherwise cost the decisions
            agent.subscribe(keys.sleeve_emg_filtered(sleeve), EmgBlock, self.on_message,
                            wanted=lambda: self.core.grasp is not None)
            # its channels and ranges: the calibration report put when the sleeve takes a model,
            # and the sleeve's current one asked for once, in case it was put before we came up
            agent.subscribe_raw(keys.sleeve_calibration_report(sleeve), self.on_calibration)
            agent.session.get(keys.sleeve_calibration(sleeve), handler=self.on_calibration_reply,
                              payload=json.dumps({"action": "report"}))
        for rid in cfg.robots:
            for key, typ in ((keys.robot_perception(rid), Perception), (keys.robot_event(rid), RobotEvent),
                             (keys.robot_state(rid), RobotState)):
                agent.subscribe(key, typ, self._robot_handler(rid))
        agent.status_extra = self.status

    def on_calibration(self, sample) -> None:
        """A sleeve calibration report (JSON): a bad one is counted and named, never fatal."""
        try:
            report = json.loads(sample.payload.to_bytes())
            if not isinstance(report, dict):
                raise ValueError("expected a JSON map")
        except ValueError as e:
            self.agent.note_decode_error(str(sample.key_expr), f"calibration report: {e}")
            return
        self.core.calibrated(report)

    def on_calibration_reply(self, reply) -> None:
        if reply.ok is None:
            return
        try:
            answer = json.loads(reply.ok.payload.to_bytes())
        except ValueError:
            return
        if isinstance(answer, dict) and isinstance(answer.get("report"), dict):
            self.agent.guarded(self.core.calibrated, answer["report"])

    def _robot_handler(self, rid: str):
        def handler(msg: Message, _key: str) -> None:
            self.publish(self.core.step(msg, rid))
        return handler

    def on_message(self, msg: Message, _key: str) -> None:
        t = time.perf_counter()
        self.publish(self.core.step(msg))
        if isinstance(msg, GestureDecision):
            self.handle_us.append((time.perf_counter() - t) * 1e6)

    def publish(self, outputs: list) -> None:
        for (kind, target), msg in outputs:
            if kind == "cmd":
                self.cmd_pub[target].put(msg)
            elif kind == "feedback":
                self.feedback_pub.put(msg)
            else:
                self.state_pub.put(msg)

    def publish_state(self) -> None:
        self.state_pub.put(self.core.state_message(time.time_ns()))

    def status(self) -> dict:
        timing = {}
        if self.handle_us:
            timing = {"decision_handling_us": percentiles(self.handle_us, digits=1)}
        return {"sleeve": self.core.sleeve, "config": self.core.cfg.path,
                "vocabulary": self.core.cfg.vocabulary.name, **self.core.status(), **timing}


def parse_renames(pairs: list[str]) -> dict[str, str]:
    out = {}
    for p in pairs:
        old, sep, new = p.partition("=")
        if not sep or not old or not new:
            raise ConfigError(f"--robot {p!r}: expected CONFIGURED_ID=DEPLOYED_ID, e.g. arm1=arm7")
        out[old] = new
    return out


def load(args, session=None) -> InterpreterConfig:
    """The command-set file checked against the capability tables: shipped, listed in the
    file, --robot-kinds files, and (with a session) what the robots advertise."""
    path = args.command_sets or args.config or DEFAULT_FILE
    renames = parse_renames(args.robot)
    given = KnownKinds()
    for f in args.robot_kinds:
        given = given.merged(load_file(f))
    if session is not None:
        doc, _where = read(path, "command sets", ConfigError)
        robots = doc.get("robots") if isinstance(doc, dict) else None
        ids = [renames.get(r, r) for r in (robots if isinstance(robots, dict) else {})]
        given = given.merged(from_status(ask_robots(session, Keys(args.namespace), ids, args.ask_robots),
                                         "--ask-robots"))
    return load_config(path, given).with_robot_ids(renames)


def ask_robots(session, keys: Keys, ids: list[str], timeout_s: float) -> dict:
    """robot id -> the capabilities its status advertises, for those that answer within timeout_s."""
    found: dict = {}
    deadline = time.monotonic() + timeout_s
    while len(found) < len(ids) and time.monotonic() < deadline:
        for rid in ids:
            if rid in found:
                continue
            for r in session.get(keys.status("robot", rid), timeout=min(1.0, timeout_s)):
                try:
                    table = json.loads(r.ok.payload.to_bytes()).get("capabilities") if r.ok else None
                except (ValueError, AttributeError):
                    table = None
                if table is not None:
                    found[rid] = table
        if len(found) < len(ids):
            time.sleep(0.2)
    return found


def describe(cfg: InterpreterConfig) -> str:
    lines = [f"{cfg.path}: vocabulary {cfg.vocabulary.name}, initial set {cfg.initial_set}"]
    by_set = {name: g for g, name in cfg.select.items()}
    for name, cs in cfg.sets.items():
        kind = "fsm" if cs.fsm else "grasp" if cs.grasp else f"{len(cs.rules)} rules"
        pose = f"pitch > {cfg.select_min_pitch_deg:g} + {by_set[name]}" if name in by_set else "not selectable"
        lines.append(f"  {name}: robot {cs.robot} ({cfg.robots[cs.robot].kind}), {kind}, selected by {pose}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = service_parser("sleevelink interpreter",
                       "Gestures + arm angles from one sleeve -> robot commands (seed 000 §IV).", default_id="i1")
    p.add_argument("--sleeve", default="s1", help="sleeve id whose gesture / imu / emg streams to read")
    p.add_argument("--command-sets", metavar="FILE",
                   help=f"command-set file (default {DEFAULT_FILE.name}; --config is an alias)")
    p.add_argument("--robot", action="append", default=[], metavar="OLD=NEW",
                   help="send a configured robot's commands to another robot id (repeatable)")
    p.add_argument("--robot-kinds", action="append", default=[], metavar="FILE",
                   help="capability tables of robot kinds (repeatable; `sleevelink robot --capabilities`)")
    p.add_argument("--ask-robots", type=float, default=0.0, metavar="S",
                   help="first ask the configured robots' status for their capabilities, waiting up to S s "
                        "(they win over the files)")
    p.add_argument("--initial-set", help="command set selected at start (default: the file's initial_set)")
    p.add_argument("--state-hz", type=float, default=5.0, help="state publication rate (>= 5 Hz by default)")
    p.add_argument("--check", action="store_true", help="validate the command-set file, print its sets and exit")
    args = p.parse_args(argv)
    if not 0.1 <= args.state_hz <= 1000:
        print("sleevelink interpreter: --state-hz must be within [0.1, 1000]", file=sys.stderr)
        return 2
    # asking the robots needs the session first; the agent answers status meanwhile
    agent = open_agent("interpreter", args) if args.ask_robots > 0 and not args.check else None
    try:
        check_id(args.sleeve, "--sleeve")
        cfg = load(args, agent.session if agent is not None else None)
        if args.initial_set is not None and args.initial_set not in cfg.sets:
            raise ConfigError(f"--initial-set {args.initial_set!r}: no such set ({', '.join(cfg.sets)})")
    except ValueError as e:  # ConfigError, or a bad id
        print(f"sleevelink interpreter: {e}", file=sys.stderr)
        if agent is not None:
            agent.close()
        return 2
    if args.initial_set:
        cfg = replace(cfg, initial_set=args.initial_set)
    if args.check:
        print(describe(cfg))
        return 0
    core = Interpreter(cfg, iid=args.id, sleeve=args.sleeve)
    agent = agent or open_agent("interpreter", args)
    shell = InterpreterShell(agent, core)
    agent.every(1.0 / args.state_hz, shell.publish_state, name="state")
    agent.log.info("sleeve %s, command sets %s, robots %s", args.sleeve, cfg.path, ", ".join(cfg.robots))
    return agent.run_forever()
