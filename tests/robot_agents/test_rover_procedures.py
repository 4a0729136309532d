"""Stored procedures and point-to-goal (seed 000 §IV-C, §IV-D, Table I) with real physics."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from robot_agents.rover_procedures import TURN_SETTLE_S, TURN_TOL, Turn
from tests.robot_agents.rover_helpers import contacts, hold_vj, rover, run_until, send

OBSTACLES = ("course_obstacle_1", "course_obstacle_2")


def _turned_deg(core, yaw0: float) -> float:
    return math.degrees(math.atan2(math.sin(core.true_rpy[2] - yaw0), math.cos(core.true_rpy[2] - yaw0)))


@pytest.mark.parametrize("name,expected,tol", [
    ("turn_left_90", 90.0, 3.0), ("turn_right_90", -90.0, 3.0), ("u_turn", 180.0, 5.0)])
def test_turns_are_closed_loop_on_heading(name, expected, tol):
    core = rover()
    yaw0 = core.true_rpy[2]
    events = send(core, "SP", name)
    assert [e.event for e in events] == ["procedure_started"]
    events = run_until(core, ("procedure_done", "procedure_failed"), 10.0)
    assert events[-1].event == "procedure_done"
    turned = _turned_deg(core, yaw0)
    err = min(abs(turned - expected), abs(turned + expected)) if expected == 180 else abs(turned - expected)
    assert err <= tol, f"{name}: turned {turned:.2f} deg"
    assert math.hypot(core.true_pos[0] - 1.0, core.true_pos[1] + 1.5) < 0.05  # in place


def test_a_turn_stopped_at_its_tolerance_edge_settles_despite_heading_jitter():
    """The field day's U-turn stopped 0.24 deg short, inside the 0.25 deg band, and the IMU's
    +-0.005 deg jitter carried it out of the band every few steps: it never reported done."""
    turn = Turn("u_turn", 0.0, math.pi / 2)
    odom = SimpleNamespace(yaw=0.0, w=0.0)
    core = SimpleNamespace(odom=odom, dt=1 / 240)
    edge = turn.target - TURN_TOL
    statuses = []
    for k in range(int(2 * TURN_SETTLE_S * 240)):
        odom.yaw = edge + (1 if k % 3 == 0 else -1) * math.radians(0.005)
        v, w, status = turn.step(core)
        statuses.append(status)
        if status == "done":
            break
    assert statuses[-1] == "done", "the jitter kept resetting the settle timer"
    assert len(statuses) <= TURN_SETTLE_S * 240 + 2     # settled in the settle time, not later
    assert all(s is None for s in statuses[:-1])


def test_u_turn_right_goes_the_other_way():
    core = rover()
    yaw0 = core.true_rpy[2]
    send(core, "SP", "u_turn", direction="right")
    core.run(0.5)
    assert _turned_deg(core, yaw0) < -10.0
    assert run_until(core, ("procedure_done",), 10.0)[-1].event == "procedure_done"
    assert abs(abs(_turned_deg(core, yaw0)) - 180.0) <= 5.0


def test_pg_goal_5_m_past_two_obstacles_is_reached_without_contact():
    core = rover()                                     # (1.0, -1.5) facing +x; obstacles at x 2.8 and 4.5
    goal = (6.0, -1.5)
    touched = []
    send(core, "PG", "goal", position=[goal[0], goal[1], 0.0])
    events = run_until(core, ("goal_reached", "goal_failed"), 60.0,
                       watch=lambda c: touched.append(sum(contacts(c, o) for o in OBSTACLES)))
    names = [e.event for e in events]
    assert names[-1] == "goal_reached", events[-1].detail
    assert "goal_progress" in names
    err = math.hypot(core.true_pos[0] - goal[0], core.true_pos[1] - goal[1])
    assert err <= 0.3
    assert max(touched) == 0
    assert core.grid.blocked().sum() > 0               # it mapped the obstacles on the way


def test_pg_goal_inside_an_obstacle_fails_with_a_reason():
    core = rover(start=((1.5, -1.5, 0.0), 0.0))
    send(core, "PG", "goal", position=[2.8, -1.5, 0.0], tolerance=0.1)
    events = run_until(core, ("goal_reached", "goal_failed"), 40.0)
    assert events[-1].event == "goal_failed"
    assert events[-1].data["reason"]
    assert contacts(core, "course_obstacle_1") == 0


def test_straight_drives_around_an_obstacle():
    core = rover()
    send(core, "SP", "straight", distance=5.0)
    touched = []
    events = run_until(core, ("procedure_done", "procedure_failed"), 60.0,
                       watch=lambda c: touched.append(sum(contacts(c, o) for o in OBSTACLES)))
    assert events[-1].event == "procedure_done"
    assert max(touched) == 0
    assert abs(core.true_pos[0] - 6.0) < 0.3 and abs(core.true_pos[1] + 1.5) < 0.3


def test_straight_without_obstacles_holds_the_line():
    core = rover("rover2")                             # into the bridge gap, 3 cm each side
    send(core, "SP", "straight", distance=1.7)
    events = run_until(core, ("procedure_done",), 10.0)
    assert events[-1].event == "procedure_done"
    assert abs(core.true_pos[0] - 3.21) < 0.02 and abs(core.true_pos[1] - 2.0) < 0.05


def test_dance_moves_and_comes_back_to_its_heading():
    core = rover()
    yaw0 = core.true_rpy[2]
    send(core, "SP", "dance")
    seen = []
    events = run_until(core, ("procedure_done",), 15.0, watch=lambda c: seen.append(_turned_deg(c, yaw0)))
    assert events[-1].event == "procedure_done"
    assert max(seen) > 30 and min(seen) < -30
    assert abs(_turned_deg(core, yaw0)) < 3.0


def test_sp_stop_and_vj_end_a_procedure():
    core = rover()
    send(core, "SP", "turn_left_90")
    core.run(0.3)
    events = send(core, "SP", "stop")
    assert [e.event for e in events] == ["procedure_failed", "procedure_done"]
    assert core.mode == "stopped" and core.activity is None
    send(core, "PG", "goal", position=[3.0, 0.0, 0.0])
    events = send(core, "VJ", "drive", linear=0.2, angular=0.0)
    assert events[0].event == "goal_failed" and "VJ" in events[0].detail


def test_commands_a_rover_does_not_take_are_rejected_with_reasons():
    core = rover()
    assert send(core, "SP", "scan")[0].event == "cmd_rejected"
    assert "scan" in send(core, "SP", "scan")[0].detail
    assert send(core, "MM", "gripper", closure=0.5)[0].event == "cmd_rejected"
    bad = send(core, "VJ", "drive", linear=0.2, angular=0.0, guard="no")
    assert bad[0].event == "cmd_rejected" and "args.guard" in bad[0].detail
    far = send(core, "PG", "goal", position=[500.0, 0.0, 0.0])
    assert far[0].event == "cmd_rejected" and "outside" in far[0].detail
    assert core.gate.counters.rejected == 5


def test_same_commands_give_the_same_physics():
    poses = []
    for _ in range(2):
        core = rover()
        hold_vj(core, 0.5, 1.0, angular=0.4)
        send(core, "SP", "turn_right_90")
        core.run(2.0)
        poses.append(core.true_pos + core.true_rpy)
    assert poses[0] == poses[1]


def test_odometry_drift_grows_with_distance():
    exact, drifting = rover(), rover(odom_drift_scale=0.15, odom_drift_heading=3.0)
    for core in (exact, drifting):
        hold_vj(core, 0.5, 2.5, angular=0.0)
        hold_vj(core, 0.0, 1.0)
    err = [c.state().extra["odom_error_m"] for c in (exact, drifting)]
    assert err[0] < 0.05                               # wheel slip only (the skid when it stops)
    assert err[1] > err[0] + 0.08


def test_pg_off_the_deck_edge_fails_and_never_falls():
    core = rover("rover1")                             # on deck_west; the goal is on deck_east, no bridge
    lowest = []
    send(core, "PG", "goal", position=[4.4, 2.0, 0.16])
    events = run_until(core, ("goal_reached", "goal_failed"), 60.0,
                       watch=lambda c: lowest.append(c.true_pos[2]))
    assert events[-1].event == "goal_failed" and events[-1].data["reason"]
    assert any(e.event == "guard_tripped" and e.data["reason"] == "ledge_front" for e in events)
    assert min(lowest) > 0.2                           # still on the deck
