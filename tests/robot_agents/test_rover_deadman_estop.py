"""Deadman and e-stop on the rover with real physics."""

from __future__ import annotations

from protocol.messages import Estop
from tests.robot_agents.rover_helpers import body_speed, hold_vj, rover, send, wheel_speed

MS = 1_000_000


def test_rover_stops_within_deadman_plus_one_step_after_the_last_vj():
    core = rover()
    hold_vj(core, 0.8, 1.0)
    last = core.now_ns - 50 * MS                      # hold_vj sends every 50 ms
    assert core.odom.v > 0.7
    step = int(round(core.dt * 1e9))
    events = []
    while not events:
        events = core.control_step(core.now_ns + step)
    assert events[0].event == "deadman"
    assert core.now_ns - last <= 300 * MS + step      # stop commanded within 300 ms + one step
    assert core.cmd_v == 0.0 and core.mode == "stopped"
    t_stop = core.now_ns
    while abs(wheel_speed(core)) > 0.01:
        core.control_step(core.now_ns + step)
    assert core.now_ns - t_stop <= 2 * step           # wheels locked within 2 steps
    while body_speed(core) > 0.02:
        core.control_step(core.now_ns + step)
    assert core.now_ns - t_stop <= 150 * MS           # and the skid ends within 0.15 s
    x = core.true_pos[0]
    core.run(1.0)
    assert abs(core.true_pos[0] - x) < 0.05           # and it stays put


def test_estop_stops_within_one_control_step_and_latches():
    core = rover()
    hold_vj(core, 0.8, 1.0)
    events = core.estop(Estop(engaged=True, reason="operator"), core.now_ns)
    assert [e.event for e in events] == ["estop"]
    assert core.cmd_v == 0.0 and core.mode == "estop"  # wheel targets zero before the next step
    v0 = body_speed(core)
    core.run(2 * core.dt)
    assert abs(wheel_speed(core)) < 0.01               # wheels locked by the second step
    assert body_speed(core) < v0 - 0.05                # braking at > 6 m/s^2 (friction-limited)
    core.run(0.15)
    assert body_speed(core) < 0.02
    send(core, "VJ", "drive", linear=0.5, angular=0.0)
    send(core, "SP", "dance")
    send(core, "PG", "goal", position=[3.0, 0.0, 0.0])
    x = core.true_pos[0]
    core.run(1.0)
    assert abs(core.true_pos[0] - x) < 0.05 and core.gate.counters.estop_blocked == 3
    assert core.estop(Estop(engaged=False), core.now_ns)[0].event == "estop_cleared"
    hold_vj(core, 0.5, 1.0)
    assert core.true_pos[0] > x + 0.3


def test_estop_ends_a_goal_with_a_reason():
    core = rover()
    send(core, "PG", "goal", position=[6.0, -1.5, 0.0])
    core.run(1.0)
    core.estop(Estop(engaged=True), core.now_ns)
    events = core.run(core.dt)
    assert any(e.event == "goal_failed" and e.data["reason"] == "estop" for e in events)
