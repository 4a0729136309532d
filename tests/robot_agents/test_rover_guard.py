"""Guarded teleoperation (seed 000 §IV-B, §V) with real physics: walls, ledges, the bridge."""

from __future__ import annotations

import pytest

from tests.robot_agents.rover_helpers import clearance, contacts, hold_vj, rover, run_until, send

# The interpreter's shipped VJ forward range (eq. 1 v_min .. v_max) is 0.1 .. 1.0 m/s.
SPEEDS = (0.1, 0.4, 0.7, 1.0)
WALL = "course_wall_end"          # its face is at x = 7.6
EDGE_X = 3.0                      # deck_west's east edge (the bridge gap starts here)


@pytest.mark.parametrize("speed", SPEEDS)
def test_vj_at_a_wall_stops_before_contact(speed):
    core = rover(start=((5.8, -2.4, 0.0), 0.0))
    touched = []
    events = hold_vj(core, speed, 1.8 / speed + 2.0, watch=lambda c: touched.append(contacts(c, WALL)))
    assert max(touched) == 0
    assert clearance(core, WALL) > 0.0
    assert abs(core.odom.v) < 0.01                     # it stopped, not just slowed
    assert core.true_pos[0] > 6.9                      # and it did drive up to the wall
    trips = [e for e in events if e.event == "guard_tripped"]
    assert trips and trips[0].data["reason"] == "obstacle_front"
    assert core.guard == "obstacle_front"


def test_vj_with_guard_off_hits_the_wall():
    core = rover(start=((5.8, -2.4, 0.0), 0.0))
    touched = []
    hold_vj(core, 0.4, 6.0, guard=False, watch=lambda c: touched.append(contacts(c, WALL)))
    assert max(touched) > 0
    assert core.guard == "off"


def test_guard_refuses_at_once_and_still_allows_backing_off():
    core = rover(start=((7.3, -2.4, 0.0), 0.0))       # deck front 0.1 m from the wall
    core.run(0.1)
    events = send(core, "VJ", "drive", linear=0.5, angular=0.0)
    assert [e.event for e in events] == ["guard_tripped"]  # refused inside the callback
    x0 = core.true_pos[0]
    hold_vj(core, -0.3, 1.0)
    assert core.true_pos[0] < x0 - 0.2
    assert core.guard == "ok"


@pytest.mark.parametrize("speed", SPEEDS)
def test_vj_at_the_deck_edge_stops_before_the_front_wheels_leave(speed):
    core = rover("rover1")                             # on deck_west at (2.0, 2.0), facing the gap
    events = hold_vj(core, speed, 1.0 / speed + 2.0)
    assert core.true_pos[0] < EDGE_X - 0.06            # wheels (on the axle) still on the deck
    assert core.true_pos[2] > 0.2                      # and it did not fall
    assert core.true_pos[0] > EDGE_X - 0.5             # it did get near the edge
    assert [e.data["reason"] for e in events if e.event == "guard_tripped"][0] == "ledge_front"


def test_backing_off_the_deck_edge_is_stopped():
    core = rover(start=((1.6, 2.0, 0.16), 0.0))       # 0.6 m from deck_west's west edge
    hold_vj(core, -0.4, 3.0)
    assert core.true_pos[0] > 1.0 + 0.06 and core.true_pos[2] > 0.2
    assert core.guard == "ledge_back"


def test_rover_b_in_the_gap_lets_rover_a_cross():
    b = rover("rover2")
    send(b, "SP", "straight", distance=1.75)
    b.run(8.0)
    assert abs(b.true_pos[1] - 2.05) < 0.03 and abs(b.true_pos[0] - 3.21) < 0.02   # deck centre at y = 2.0
    a = rover("rover1")
    a.set_peer("rover2", "rover", b.state().pose)     # what rover A's shell does with B's state
    assert "rover2" in a.peers
    hold_vj(a, 0.4, 10.0)
    assert a.true_pos[0] > 4.0 and a.true_pos[2] > 0.2  # across, on deck_east
    assert a.guard == "ledge_front"                    # and stopped at deck_east's far edge


def test_rover_a_crosses_the_bridge_with_sp_straight():
    b = rover("rover2")
    send(b, "SP", "straight", distance=1.75)
    b.run(8.0)
    a = rover("rover1")
    a.set_peer("rover2", "rover", b.state().pose)
    send(a, "SP", "straight", distance=3.0)
    events = a.run(15.0)
    assert [e.event for e in events] == ["procedure_done"]   # no guard trip on the way
    assert a.true_pos[0] == pytest.approx(5.0, abs=0.05) and a.true_pos[2] > 0.2


def test_rover_a_reaches_a_pg_goal_across_the_bridge():
    b = rover("rover2")
    send(b, "SP", "straight", distance=1.75)
    b.run(8.0)
    a = rover("rover1")
    a.set_peer("rover2", "rover", b.state().pose)
    send(a, "PG", "goal", position=[4.4, 2.0, 0.16])
    lowest = []
    events = run_until(a, ("goal_reached", "goal_failed"), 20.0, watch=lambda c: lowest.append(c.true_pos[2]))
    assert events[-1].event == "goal_reached", events[-1].detail
    assert a.true_pos[0] > 4.1 and min(lowest) > 0.2
