"""The command gate every robot shares: TTL, per-source seq, e-stop latch, deadman, latency."""

from __future__ import annotations

from protocol.capabilities import number
from protocol.messages import Estop, RobotCommand
from robot_agents.base import Rejected, RobotCore, command
from robot_agents.lease import CONTROL_COMMANDS, Lease
from robot_agents.params import RobotParams

T0 = 5_000_000_000_000
MS = 1_000_000


class Recorder(RobotCore):
    """A core without physics that records what reaches it."""

    kind = "recorder_bot"

    def __init__(self, lease_ms: float = 0.0, **kw):
        super().__init__("rec", RobotParams(**kw))
        self.lease = Lease(lease_ms)   # as the shell does with --lease-ms
        self.applied, self.halts, self.moving = [], [], False

    @command("VJ", "drive", continuous=True, args={"linear": number(-1, 1), "angular": number(-1, 1)})
    @command("SP", "dance")
    @command("SP", "u_turn")
    def _apply(self, cmd, now_ns):
        self.applied.append(cmd.seq)
        self.moving = True
        return []

    @command("SP", "refuse")
    def _refuse(self, cmd, now_ns):
        raise Rejected("not today")

    def halt(self, reason):
        self.halts.append(reason)
        self.moving = False

    def physics_step(self, now_ns):
        return []

    def state_fields(self):
        return {"mode": "moving" if self.moving else "idle"}


def cmd(seq, t_ns, ctype="VJ", name="drive", source="interp", ttl_ms=200, decision_t_ns=0):
    args = {"linear": 0.1, "angular": 0.0} if (ctype, name) == ("VJ", "drive") else {}
    if ctype == "SP":
        args = {}
    return RobotCommand(seq=seq, t_ns=t_ns, ctype=ctype, name=name, args=args, source=source,
                        ttl_ms=ttl_ms, decision_t_ns=decision_t_ns)


def test_stale_commands_are_ignored_and_counted():
    core = Recorder()
    core.handle(cmd(1, T0 - 300 * MS), T0)             # 300 ms old, ttl 200 ms
    core.handle(cmd(2, T0 - 100 * MS), T0)
    assert core.applied == [2]
    assert core.gate.counters.stale == 1 and core.gate.counters.applied == 1


def test_out_of_order_commands_are_ignored_per_source():
    core = Recorder()
    for seq, src in ((5, "a"), (4, "a"), (5, "a"), (1, "b"), (6, "a")):
        core.handle(cmd(seq, T0, source=src), T0)
    assert core.applied == [5, 1, 6]
    assert core.gate.counters.out_of_order == 2


def test_a_restarted_source_is_accepted_again():
    core = Recorder()
    core.handle(cmd(900, T0), T0)
    core.handle(cmd(1, T0 + 2000 * MS), T0 + 2000 * MS)  # seq began again, much newer stamp
    assert core.applied == [900, 1]


def test_estop_halts_latches_and_clears():
    core = Recorder()
    core.handle(cmd(1, T0), T0)
    events = core.estop(Estop(engaged=True, reason="test"), T0)
    assert [e.event for e in events] == ["estop"] and core.halts == ["estop"] and not core.moving
    assert core.estop(Estop(engaged=True), T0) == []   # already latched: no second event
    core.handle(cmd(2, T0 + MS), T0 + MS)
    core.handle(cmd(3, T0 + MS, ctype="SP", name="dance"), T0 + MS)
    assert core.applied == [1] and core.gate.counters.estop_blocked == 2
    assert core.state().estop is True
    assert [e.event for e in core.estop(Estop(engaged=False), T0 + 2 * MS)] == ["estop_cleared"]
    core.handle(cmd(4, T0 + 3 * MS), T0 + 3 * MS)
    assert core.applied == [1, 4] and core.state().estop is False


def test_stop_is_honoured_during_estop():
    core = Recorder()
    core.estop(Estop(engaged=True), T0)
    events = core.handle(cmd(1, T0, ctype="STOP", name="stop"), T0)
    assert events[0].event == "mode" and core.halts[-1] == "stop"


def test_deadman_halts_after_the_configured_time_once():
    core = Recorder(deadman_ms=120)
    core.handle(cmd(1, T0), T0)
    step = int(core.dt * 1e9)
    events, t = [], T0
    while not events:
        t += step
        events = core.control_step(t)
    assert events[0].event == "deadman" and core.halts == ["deadman"]
    assert 120 * MS < t - T0 <= 120 * MS + step
    assert core.run(1.0) == [] and core.gate.counters.deadman_trips == 1


def test_sp_commands_do_not_arm_the_deadman():
    core = Recorder()
    core.handle(cmd(1, T0, ctype="SP", name="dance"), T0)
    assert core.run(1.0, T0) == [] and core.halts == []


def test_refused_commands_give_an_event_and_a_count():
    core = Recorder()
    events = core.handle(cmd(1, T0, ctype="SP", name="refuse"), T0)
    assert events[0].event == "cmd_rejected" and events[0].detail == "not today"
    assert core.gate.counters.rejected == 1 and core.gate.counters.applied == 0


def test_latency_is_applied_time_minus_decision_time():
    core = Recorder()
    for i in range(100):
        t = T0 + i * 50 * MS
        clock = iter([t + (i % 10) * MS // 10]).__next__   # applied 0.0 .. 0.9 ms after receipt
        core.handle(cmd(i + 1, t, decision_t_ns=t - 2 * MS), t, clock=clock)
    s = core.status()["latency_ms"]
    assert s["n"] == 100
    assert 2.4 <= s["p50"] <= 2.5 and 2.85 <= s["p99"] <= 2.9
    st = core.state()
    assert st.applied_t_ns - st.applied_decision_t_ns == 2 * MS + 9 * MS // 10
    assert core.status()["counters"]["applied"] == 100


def test_autonomy_after_a_vj_stream_is_not_killed_by_its_deadman():
    core = Recorder()
    core.handle(cmd(1, T0), T0)
    core.handle(cmd(2, T0 + 100 * MS, ctype="SP", name="dance"), T0 + 100 * MS)
    assert core.run(1.0, T0 + 100 * MS) == [] and core.halts == []
    assert core.gate.status(core.now_ns)["armed"] is False


def test_commands_outside_the_capability_table_or_its_arg_spec_are_rejected_by_name():
    core = Recorder()
    events = core.handle(cmd(1, T0, ctype="MM", name="ee"), T0)
    assert events[0].event == "cmd_rejected" and "takes no MM ee command" in events[0].detail
    bad = RobotCommand(seq=2, t_ns=T0, ctype="VJ", name="drive", args={"linear": 3.0, "angular": 0.0},
                       source="interp", ttl_ms=200)
    events = core.handle(bad, T0)
    assert events[0].event == "cmd_rejected" and events[0].detail.startswith("args.linear: 3.0 out of range")
    assert core.applied == [] and core.gate.counters.rejected == 2


def test_the_capability_table_is_the_handler_table_and_is_in_status():
    gate = {("CTL", n) for n in CONTROL_COMMANDS}   # the lease's and confirmation's, every kind's
    assert set(Recorder.handlers) == set(Recorder.capabilities.commands) - gate
    assert set(Recorder.capabilities.commands) == {("VJ", "drive"), ("SP", "dance"), ("SP", "u_turn"),
                                                   ("SP", "refuse"), ("STOP", "stop"), *gate}
    table = Recorder().status()["capabilities"]
    assert table["kind"] == "recorder_bot"
    drive = next(c for c in table["commands"] if c["name"] == "drive")
    assert drive == {"type": "VJ", "name": "drive", "continuous": True,
                     "args": {"linear": {"type": "number", "min": -1, "max": 1},
                              "angular": {"type": "number", "min": -1, "max": 1}}}
