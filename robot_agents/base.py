"""What every robot core shares: the command gate, deadman, e-stop latch, latency.

How a robot uses it (rover, arm and hand all do this):

    @dataclass(frozen=True)
    class ArmParams(RobotParams):              # typed parameters; the shell makes flags of them
        max_joint_speed: float = param(1.5, "arm joint speed limit, rad/s", lo=0.05, hi=10.0)

    class ArmCore(RobotCore):
        kind = "arm"
        default_world = "table.yaml"           # a file in robot_agents/worlds/
        Params = ArmParams

        def __init__(self, rid, world=None, params=None):   # one shape for every core
            super().__init__(rid, params)
            ...

        @command("MM", "ee", continuous=True, args={"position": vector(3, -10, 10)})
        def _mm_ee(self, cmd, now_ns):          # a command that passed the gate and its arg spec
            ...set actuator targets...          # raise Rejected("why") to refuse it
            return [events]                     # RobotEvent list (use self.event(...))

        def halt(self, reason):                 # deadman, e-stop, STOP: zero every target
        def physics_step(self, now_ns):         # one 240 Hz control step + p.stepSimulation
            return [events]
        def state_fields(self):                 # pose / joints / velocity / mode / guard / extra
            return {"pose": (...), "mode": "idle"}

Each ``@command`` both declares a capability (protocol/capabilities.py: type,
name, argument spec, continuous) and registers its handler, so a kind's
capability table and its dispatch table ``{(ctype, name): handler}`` are the
same declaration: the class's ``capabilities`` (advertised in status) is built
from them. STOP stop is declared here, for every kind.

The shell (robot_agents/shell.py) calls, under the agent lock:
``handle(cmd, now_ns, clock)`` from the command subscriber, ``estop(msg, now_ns)``
from the e-stop subscriber, ``control_step(now_ns)`` at 240 Hz and
``state(now_ns)`` for publishing. Tests call the same methods with a
synthetic clock (``run(seconds)`` steps with now advancing by ``dt``), so the
core never reads the wall clock itself and a command sequence replays to the
same physics.

Gate order (interfaces.md): stale (t_ns + ttl_ms < now) -> ignored and counted;
out of order (seq not increasing per source) -> ignored and counted; e-stop
latched -> ignored and counted (STOP is always honoured); a command the kind
does not declare, or whose args do not fit its spec -> ``cmd_rejected``;
otherwise its handler. Continuous commands (declared ``continuous=True``) arm
the deadman: with no fresh one for ``deadman_ms`` the core halts and emits a
``deadman`` event.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import msgspec

from protocol.capabilities import STOP, Arg, Capabilities, Command
from protocol.messages import Estop, RobotCommand, RobotEvent, RobotState
from protocol.schema import ProtocolError
from runtime.stats import percentiles

from .lease import CONTROL, CONTROL_COMMANDS, Lease, expire
from .params import RobotParams
from .pending import Pending

CONTROL_HZ = 240.0
DEFAULT_DEADMAN_MS = RobotParams.deadman_ms
# A publisher whose seq went backwards but whose stamp is this much newer restarted
# (its seq began again at 1); a reordered packet is never that much newer.
SEQ_RESTART_NS = 1_000_000_000


class Rejected(Exception):
    """Raised by a command handler to refuse a command; the message is the reason."""


Handler = Callable[[Any, RobotCommand, int], "list[RobotEvent] | None"]
GATE_COMMANDS = tuple(Command(CONTROL, n, doc="lease and confirmation: handled by the command gate")
                      for n in CONTROL_COMMANDS)


def command(ctype: str, name: str, *, continuous: bool = False, args: dict[str, Arg] | None = None,
            doc: str = "") -> Callable[[Handler], Handler]:
    """Declare that this kind accepts (ctype, name) and that the decorated method handles it.

    Stack several on one method for commands that share a handler. The handler gets the
    command with its args checked against ``args`` (defaults are the handler's business)."""
    spec = Command(ctype, name, dict(args or {}), continuous, doc)

    def mark(fn: Handler) -> Handler:
        fn.__commands__ = (spec, *getattr(fn, "__commands__", ()))  # in the order written
        return fn
    return mark


@dataclass
class Counters:
    received: int = 0
    applied: int = 0
    stale: int = 0
    out_of_order: int = 0
    estop_blocked: int = 0
    rejected: int = 0
    deadman_trips: int = 0
    estops: int = 0
    lease_refused: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


class LatencyTracker:
    """Decision-to-actuation latency: applied_t_ns - decision_t_ns, last ``keep`` samples."""

    def __init__(self, keep: int = 2000):
        self._ms: deque[float] = deque(maxlen=keep)

    def record(self, decision_t_ns: int, applied_t_ns: int) -> None:
        if decision_t_ns > 0:
            self._ms.append((applied_t_ns - decision_t_ns) / 1e6)

    def summary(self) -> dict[str, Any]:
        return percentiles(self._ms)


@dataclass
class CommandGate:
    """TTL, per-source sequence and e-stop checks; the deadman clock."""

    deadman_ms: float = DEFAULT_DEADMAN_MS
    counters: Counters = field(default_factory=Counters)
    estop_engaged: bool = False
    last_continuous_ns: int | None = None   # receipt time of the last applied continuous command
    _last_seq: dict[str, tuple[int, int]] = field(default_factory=dict)  # source -> (seq, t_ns)

    def check(self, cmd: RobotCommand, now_ns: int) -> str | None:
        """None when the command may be applied, else why not (and counted)."""
        self.counters.received += 1
        if cmd.t_ns + cmd.ttl_ms * 1_000_000 < now_ns:
            self.counters.stale += 1
            return "stale"
        last = self._last_seq.get(cmd.source)
        if last is not None and cmd.seq <= last[0] and cmd.t_ns < last[1] + SEQ_RESTART_NS:
            self.counters.out_of_order += 1
            return "out_of_order"
        self._last_seq[cmd.source] = (cmd.seq, cmd.t_ns)
        if self.estop_engaged and cmd.ctype != "STOP":
            self.counters.estop_blocked += 1
            return "estop"
        return None

    def deadman_due(self, now_ns: int) -> bool:
        return (self.last_continuous_ns is not None
                and now_ns - self.last_continuous_ns > self.deadman_ms * 1e6)

    def status(self, now_ns: int) -> dict[str, Any]:
        armed = self.last_continuous_ns is not None
        return {"deadman_ms": self.deadman_ms, "armed": armed,
                "age_ms": round((now_ns - self.last_continuous_ns) / 1e6, 1) if armed else None}


class RobotCore(ABC):
    """A robot's pure core: commands in, events and states out, physics inside.

    Subclasses set ``kind``, ``default_world`` and ``Params`` (a RobotParams
    dataclass), declare their commands with ``@command`` and implement
    ``halt``, ``physics_step`` and ``state_fields`` (see the module docstring).
    Every core is built as ``Core(rid, world=None, params=None)``.
    """

    kind: str = ""
    default_world: str = ""
    Params: type[RobotParams] = RobotParams
    dt: float = 1.0 / CONTROL_HZ
    # (ctype, name, args) the bench sends first so the world is as busy as in use
    bench_commands: tuple = ()
    # built by __init_subclass__ from the @command declarations (this class's and its bases')
    capabilities: Capabilities
    handlers: dict[tuple[str, str], Handler]

    def __init_subclass__(cls, **kw: Any) -> None:
        super().__init_subclass__(**kw)
        handlers: dict[tuple[str, str], Handler] = {}
        specs: dict[tuple[str, str], Command] = {}
        for klass in reversed(cls.__mro__):
            for fn in vars(klass).values():
                for spec in getattr(fn, "__commands__", ()):
                    handlers[spec.key], specs[spec.key] = fn, spec
        cls.handlers = handlers
        if cls.kind:  # CTL commands are the gate's (lease, confirm), accepted before any handler
            cls.capabilities = Capabilities.of(cls.kind, [*specs.values(), *GATE_COMMANDS])

    def __init__(self, rid: str, params: RobotParams | None = None):
        self.id = rid
        self.params = params if params is not None else self.Params()
        self.gate = CommandGate(deadman_ms=self.params.deadman_ms)
        self.lease = Lease(0.0)           # robot_agents/lease.py; the shell turns it on (--lease-ms)
        self.pending = Pending()          # robot_agents/pending.py: autonomy waiting for a confirm
        self.latency = LatencyTracker()
        self.now_ns = 0
        self.last_step_ns = 0   # the core's clock at the last control step
        self.steps = 0
        self.last_cmd_seq = -1
        self.applied_decision_t_ns = 0
        self.applied_t_ns = 0
        self.halt_reason = ""

    # -- subclass hooks -----------------------------------------------------
    @command(*STOP, doc="stop now: halt every motion, drop procedures and goals")
    def _stop(self, cmd: RobotCommand, now_ns: int) -> list[RobotEvent]:
        self.pending.drop()
        self.halt("stop")
        return [self.event("mode", "stopped by STOP", mode="stopped")]

    @abstractmethod
    def halt(self, reason: str) -> None:
        """Zero every motion target and drop procedures / goals, now."""

    @abstractmethod
    def physics_step(self, now_ns: int) -> list[RobotEvent]:
        """One control step: controllers, guards, then one p.stepSimulation()."""

    @abstractmethod
    def state_fields(self) -> dict[str, Any]:
        """RobotState fields this robot fills: pose, joints, velocity, mode, guard, extra."""

    # whether the core wants other robots' states (set_peer); the shell subscribes only then
    mirrors_peers: bool = False

    def set_peer(self, peer_id: str, kind: str, pose: tuple) -> None:
        """Another robot's published pose (the shell mirrors peers); default: ignore."""

    def drop_peer(self, peer_id: str) -> None:
        """A peer that stopped publishing (the shell calls this after PEER_TIMEOUT_S)."""

    def perception(self, now_ns: int) -> Any | None:
        """A Perception message to publish, or None."""
        return None

    def status_fields(self) -> dict[str, Any]:
        """Extra readable status for this robot kind."""
        return {}

    # -- what the shell and tests call --------------------------------------
    def event(self, event: str, detail: str = "", /, **data: Any) -> RobotEvent:
        """A RobotEvent stamped now; ``data`` keys are free (even ``name``)."""
        return RobotEvent(t_ns=self.now_ns, event=event, detail=detail, data=data)

    def handle(self, cmd: RobotCommand, now_ns: int,
               clock: Callable[[], int] | None = None) -> list[RobotEvent]:
        """Gate, then apply. ``clock`` (the shell passes time.time_ns) stamps applied_t_ns
        after the targets are set; without it applied_t_ns = now_ns."""
        self.now_ns = max(self.now_ns, now_ns)
        why = self.gate.check(cmd, now_ns)
        if why is not None:
            return []
        accepted, notes = self.lease.check(cmd.source, cmd.ctype, cmd.name, now_ns)
        events = [self.event(e, detail, **data) for e, detail, data in notes]
        if not accepted:
            self.gate.counters.lease_refused += 1
            return events
        if cmd.ctype == CONTROL:
            cmd = self._control(cmd, now_ns, events)
            if cmd is None:
                return events
        elif cmd.ctype in ("SP", "PG") and cmd.args.get("confirm") == "pending":
            e, detail, data = self.pending.hold(cmd, now_ns)
            return events + [self.event(e, detail, **data)]
        return events + self._execute(cmd, now_ns, clock)

    def _control(self, cmd: RobotCommand, now_ns: int, events: list[RobotEvent]) -> RobotCommand | None:
        """CTL: the lease's own commands are done; confirm returns the command to start, cancel halts."""
        if cmd.name == "confirm":
            start, (e, detail, data) = self.pending.confirm(cmd.source, now_ns)
            events.append(self.event(e, detail, **data))
            return start
        if cmd.name == "cancel":
            self.pending.drop()
            self.halt("cancel")
            self.gate.last_continuous_ns = None
            events.append(self.event("cancelled", f"by {cmd.source}", source=cmd.source))
        return None

    def _execute(self, cmd: RobotCommand, now_ns: int, clock: Callable[[], int] | None) -> list[RobotEvent]:
        try:
            spec = self.capabilities.command(cmd.ctype, cmd.name)
            checked = msgspec.structs.replace(cmd, args=spec.check_args(cmd.args))  # lists become tuples
            events = self.handlers[spec.key](self, checked, now_ns) or []
        except (Rejected, ProtocolError) as e:
            self.gate.counters.rejected += 1
            return [self.event("cmd_rejected", str(e), ctype=cmd.ctype, name=cmd.name, seq=cmd.seq)]
        self.gate.counters.applied += 1
        if spec.continuous:
            self.gate.last_continuous_ns = now_ns
        else:  # the stream ended explicitly, or autonomy (SP, PG) took over: nothing to expire
            self.gate.last_continuous_ns = None
        self.last_cmd_seq = cmd.seq
        self.applied_decision_t_ns = cmd.decision_t_ns
        self.applied_t_ns = clock() if clock is not None else now_ns
        self.latency.record(cmd.decision_t_ns, self.applied_t_ns)
        return events

    def estop(self, msg: Estop, now_ns: int) -> list[RobotEvent]:
        """Engage (halt now, latch) or clear the e-stop."""
        self.now_ns = max(self.now_ns, now_ns)
        if msg.engaged:
            self.pending.drop()
            self.halt("estop")
            self.gate.last_continuous_ns = None
            if self.gate.estop_engaged:
                return []
            self.gate.estop_engaged = True
            self.gate.counters.estops += 1
            return [self.event("estop", msg.reason, source=msg.source)]
        if not self.gate.estop_engaged:
            return []
        self.gate.estop_engaged = False
        return [self.event("estop_cleared", msg.reason, source=msg.source)]

    def control_step(self, now_ns: int) -> list[RobotEvent]:
        """Deadman check, then one physics step."""
        prev_ns, self.last_step_ns = self.last_step_ns, now_ns
        self.now_ns = max(self.now_ns, now_ns)
        events = [self.event(e, detail, **data) for e, detail, data in expire(self.lease, now_ns)
                  + self.pending.expire(now_ns)]
        if self.gate.deadman_due(now_ns):
            age_ms = (now_ns - self.gate.last_continuous_ns) / 1e6
            self.gate.last_continuous_ns = None
            self.gate.counters.deadman_trips += 1
            self.halt("deadman")
            # step_ms: since the step before, on the core's clock; that step found the command
            # fresh, so age_ms <= deadman_ms + step_ms at any speed of the host
            events.append(self.event("deadman", f"no fresh continuous command for {age_ms:.0f} ms",
                                     age_ms=age_ms, step_ms=(now_ns - prev_ns) / 1e6 if prev_ns else 0.0))
        if self.gate.estop_engaged:
            self.halt("estop")  # anything a procedure set since is dropped again
        events += self.physics_step(now_ns)
        self.steps += 1
        return events

    def run(self, seconds: float, now_ns: int | None = None) -> list[RobotEvent]:
        """Step ``seconds`` of physics with a synthetic clock advancing dt per step (tests, bench)."""
        t = self.now_ns if now_ns is None else now_ns
        step_ns = int(round(self.dt * 1e9))
        events: list[RobotEvent] = []
        for _ in range(int(round(seconds / self.dt))):
            t += step_ns
            events += self.control_step(t)
        return events

    def state(self, now_ns: int | None = None) -> RobotState:
        fields = self.state_fields()
        fields["extra"] = {**fields.get("extra", {}), **self.intent_state(self.now_ns if now_ns is None else now_ns)}
        return RobotState(t_ns=self.now_ns if now_ns is None else now_ns, kind=self.kind,
                          estop=self.gate.estop_engaged, last_cmd_seq=self.last_cmd_seq,
                          applied_decision_t_ns=self.applied_decision_t_ns,
                          applied_t_ns=self.applied_t_ns, **fields)

    def status(self) -> dict[str, Any]:
        fields = self.state_fields()
        return {
            "robot_kind": self.kind,
            "capabilities": self.capabilities.to_json(),
            "mode": fields.get("mode", ""),
            "pose": [round(float(v), 4) for v in fields.get("pose", ())],
            "guard": fields.get("guard", "ok"),
            "deadman": self.gate.status(self.now_ns),
            "estop": self.gate.estop_engaged,
            "counters": self.gate.counters.as_dict(),
            "latency_ms": self.latency.summary(),
            "sim_steps": self.steps,
            **self.intent_state(self.now_ns),
            **self.status_fields(),
        }

    def intent_state(self, now_ns: int) -> dict[str, Any]:
        """Who holds the lease, and the command waiting for a confirm (a viewer draws its goal)."""
        out: dict[str, Any] = {"lease": self.lease.state(now_ns)}
        pending = self.pending.state(now_ns)
        if pending is not None:
            out["pending"] = pending
        return out
