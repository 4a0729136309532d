"""One operator per robot (robot_agents/lease.py) and confirmation before autonomy
(robot_agents/pending.py), in the core every robot shares, and end to end from the
interpreter core into a real PyBullet rover."""

from __future__ import annotations

import math
from pathlib import Path

from interpreter.config import load_config
from interpreter.core import Interpreter
from protocol.messages import Estop, RobotCommand
from robot_agents.lease import Lease
from tests.interpreter.interp_stream import T0 as IT0
from tests.interpreter.interp_stream import seg as plain_seg
from tests.interpreter.interp_stream import stream
from tests.robot_agents.rover_helpers import rover
from tests.robot_agents.test_base_gate import MS, T0, Recorder


def seg(gesture, ms, **kw):
    """A segment with the muscles clearly active (myo8.yaml's intent gate wants rho_norm >= 0.05)."""
    return plain_seg(gesture, ms, rho_norm=0.5, **kw)


MYO8 = Path(__file__).resolve().parents[2] / "interpreter" / "command_sets" / "myo8.yaml"
_seq: dict[str, int] = {}


def cmd(source, t_ns, ctype="VJ", name="drive", **args):
    _seq[source] = _seq.get(source, 0) + 1
    if (ctype, name) == ("VJ", "drive"):
        args = {"linear": 0.1, "angular": 0.0, **args}
    return RobotCommand(seq=_seq[source], t_ns=t_ns, ctype=ctype, name=name, args=args, source=source,
                        ttl_ms=500, decision_t_ns=t_ns)


def names(events):
    return [e.event for e in events]


def test_the_lease_holder_alone_commands_until_silence_release_or_take_over():
    core = Recorder(lease_ms=1000)
    t = T0
    assert names(core.handle(cmd("i1", t), t)) == ["lease_granted"]
    ev = core.handle(cmd("i2", t + 10 * MS), t + 10 * MS)
    assert names(ev) == ["lease_refused"] and ev[0].data == {"holder": "i1", "refused": "i2"}
    assert core.handle(cmd("i2", t + 20 * MS), t + 20 * MS) == []      # refused again, told once a second
    assert core.handle(cmd("i2", t + 20 * MS, "STOP", "stop"), t + 20 * MS) == []  # not even a STOP
    assert len(core.applied) == 1 and core.gate.counters.lease_refused == 3
    core.handle(cmd("i1", t + 900 * MS, "CTL", "renew"), t + 900 * MS)  # renewed: i1 keeps it past 1 s
    assert names(core.handle(cmd("i2", t + 1500 * MS), t + 1500 * MS)) == ["lease_refused"]
    # silence: the control loop frees the robot, and the next source gets it
    assert names(core.control_step(t + 2000 * MS)) == ["lease_expired", "deadman"]
    assert core.state(t + 2000 * MS).extra["lease"]["holder"] == ""
    assert names(core.handle(cmd("i2", t + 2100 * MS), t + 2100 * MS)) == ["lease_granted"]
    assert core.status()["lease"]["holder"] == "i2"
    # an explicit take-over is granted at once and says from whom
    ev = core.handle(cmd("i1", t + 2200 * MS, "CTL", "take_over"), t + 2200 * MS)
    assert names(ev) == ["lease_taken_over"] and ev[0].data == {"holder": "i1", "previous": "i2"}
    assert names(core.handle(cmd("i2", t + 2300 * MS), t + 2300 * MS)) == ["lease_refused"]
    assert names(core.handle(cmd("i1", t + 2400 * MS, "CTL", "release"), t + 2400 * MS)) == ["lease_released"]
    assert names(core.handle(cmd("i2", t + 2500 * MS), t + 2500 * MS)) == ["lease_granted"]
    # anyone may e-stop: the e-stop is not a command and has no lease
    assert names(core.estop(Estop(engaged=True, source="i1"), t + 2600 * MS)) == ["estop"]
    assert core.halts[-1] == "estop" and core.status()["lease"]["takeovers"] == 1


def test_without_leases_any_source_commands():
    core = Recorder()
    core.handle(cmd("a", T0), T0)
    core.handle(cmd("b", T0 + MS), T0 + MS)
    assert len(core.applied) == 2 and core.status()["lease"] == {"enabled": False}


def test_a_pending_command_waits_for_its_confirm_and_shows_in_state():
    core = Recorder()
    t = T0
    ev = core.handle(cmd("i1", t, "SP", "u_turn", confirm="pending", confirm_timeout_ms=1000), t)
    assert names(ev) == ["pending"] and core.applied == []
    assert core.state(t).extra["pending"]["name"] == "u_turn"
    assert names(core.handle(cmd("i2", t + MS, "CTL", "confirm"), t + MS)) == ["cmd_rejected"]  # not its own
    ev = core.handle(cmd("i1", t + 2 * MS, "CTL", "confirm"), t + 2 * MS)
    assert names(ev) == ["confirmed"] and len(core.applied) == 1 and "pending" not in core.state(t).extra
    core.handle(cmd("i1", t + 3 * MS, "SP", "u_turn", confirm="pending", confirm_timeout_ms=1000), t + 3 * MS)
    assert names(core.control_step(t + 1100 * MS)) == ["pending_expired"]
    assert names(core.handle(cmd("i1", t + 1200 * MS, "CTL", "confirm"), t + 1200 * MS)) == ["cmd_rejected"]
    assert len(core.applied) == 1
    ev = core.handle(cmd("i1", t + 1300 * MS, "CTL", "cancel"), t + 1300 * MS)
    assert names(ev) == ["cancelled"] and core.halts[-1] == "cancel"


CONFIRM = """    confirm:
      types: [PG, SP]
      confirm: {gesture: fist, pitch_at_or_below: -60}
      cancel: {gesture: ulnar_deviation, pitch_at_or_below: -60}
      timeout_ms: 2000
"""


def drive(interp, robot, segments, t0, settle_s=0.0):
    """Interpreter core -> rover core: every rover1 command is handled at its own stamp."""
    msgs = stream(segments, t0=t0)
    for m in msgs:
        if m.t_ns > robot.now_ns:
            robot.run((m.t_ns - robot.now_ns) / 1e9)
        for (kind, target), out in interp.step(m):
            if kind == "cmd" and target == "rover1":
                robot.handle(out, robot.now_ns)
    if settle_s:
        robot.run(settle_s)
    return msgs[-1].t_ns


def test_unconfirmed_goal_never_moves_the_rover_a_confirmed_one_does(tmp_path):
    path = tmp_path / "myo8-confirm.yaml"
    path.write_text(MYO8.read_text().replace("  rover1:\n    robot: rover1\n",
                                             "  rover1:\n    robot: rover1\n" + CONFIRM, 1))
    interp = Interpreter(load_config(path), iid="i1")
    robot = rover("rover1")
    robot.lease = Lease(3000)  # as the shell builds it
    robot.now_ns = IT0
    robot.run(0.5)
    start = robot.state().pose[:2]
    point = [seg("radial_deviation", 500, forearm=(0.0, -25.0, 0.0)), seg("rest", 200)]
    drive(interp, robot, point, robot.now_ns)
    pending = robot.state().extra["pending"]
    assert pending["ctype"] == "PG" and pending["name"] == "goal" and len(pending["args"]["position"]) == 3
    robot.run(4.0)  # past the 2 s timeout: dropped, never started
    assert "pending" not in robot.state().extra
    assert math.dist(robot.state().pose[:2], start) < 0.02
    # pointed again and confirmed within the timeout: the rover drives to the goal
    drive(interp, robot, point + [seg("fist", 500, forearm=(0.0, -70.0, 0.0)), seg("rest", 100)],
              robot.now_ns, settle_s=3.0)
    moved = math.dist(robot.state().pose[:2], start)
    assert robot.state().mode == "pg" and moved > 0.3, (robot.state().mode, moved)
    # a cancel aborts the running goal
    drive(interp, robot, [seg("ulnar_deviation", 500, forearm=(0.0, -70.0, 0.0))], robot.now_ns)
    robot.run(1.0)
    assert robot.state().mode != "pg" and abs(robot.state().velocity[0]) < 0.05
