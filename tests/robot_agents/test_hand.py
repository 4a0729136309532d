"""The hand in real physics: Table I's finger commands, proportional closure, the force limit."""

from __future__ import annotations

import numpy as np
import pytest

from protocol.messages import Estop
from robot_agents.hand import HandCore
from robot_agents.world import WorldError
from tests.robot_agents.arm_helpers import T0, named, send


def hand(world: str = "hand.yaml") -> HandCore:
    core = HandCore("hand-test", world)
    core.now_ns = T0
    return core


def hold(core, closure, seconds: float = 0.8) -> list:
    """MM fingers repeated every 50 ms, as the interpreter does while a gesture is held."""
    events = []
    for _ in range(int(round(seconds / 0.05))):
        events += send(core, "MM", "fingers", closure=list(closure))
        events += core.run(0.05)
    return events


# seed 000 Table I: close finger 1, 2, 3, 4-5, all; open all (order f1, f2, f3, f45)
TABLE_I = [
    ([1, 0, 0, 0], "close finger 1"),
    ([0, 1, 0, 0], "close finger 2"),
    ([0, 0, 1, 0], "close finger 3"),
    ([0, 0, 0, 1], "close fingers 4-5"),
    ([1, 1, 1, 1], "close fingers 1-5"),
    ([0, 0, 0, 0], "open all fingers"),
    ([0.3, 0.6, 0.5, 0.8], "proportional closure"),
]


@pytest.mark.parametrize("closure,what", TABLE_I, ids=[w for _, w in TABLE_I])
def test_each_mm_command_gives_the_expected_closures(closure, what):
    h = hand()
    hold(h, closure)
    assert np.abs(np.array(h.closures()) - closure).max() < 0.02, (what, h.closures())
    q = h.joint_angles()
    assert abs(q[3] - q[4]) < 0.01  # ring and little move together
    assert h.state().joints == pytest.approx(closure, abs=0.02)
    h.close()


def test_sp_close_and_open():
    h = hand()
    send(h, "SP", "close")
    h.run(1.0)
    assert min(h.closures()) > 0.98
    send(h, "SP", "open")
    h.run(1.0)
    assert max(h.closures()) < 0.02
    h.close()


def test_closing_on_an_object_stops_at_the_force_limit():
    h = hand("hand_object.yaml")
    forces = []
    for _ in range(30):  # 1.5 s of "close all"
        send(h, "MM", "fingers", closure=[1, 1, 1, 1])
        for _ in range(12):
            h.control_step(h.now_ns + int(round(h.dt * 1e9)))
            forces.append(h.group_forces())
    late = np.array(forces[-120:])  # the last 0.5 s
    c = h.closures()
    for i, g in ((0, "f1"), (1, "f2"), (3, "f45")):
        assert c[i] < 0.6, (g, c)  # stopped on the object, far from closed
        assert 0.3 * h.force_limit < late[:, i].mean() <= 1.3 * h.force_limit, (g, late[:, i].mean())
    assert late[:, 2].mean() <= 1.3 * h.force_limit  # the thumb, wherever it meets the block
    assert "force_limit" in h.state().guard or h.state().extra["at_limit"]
    block = h.world.p.getBasePositionAndOrientation(h.world.body["block"])[0]
    assert block[2] > 0.02  # still lying in the hand
    h.close()


def test_deadman_stops_closing_fingers():
    h = hand()
    send(h, "MM", "fingers", closure=[1, 1, 1, 1])
    events = h.run(0.3 + 2 * h.dt)
    assert named(events, "deadman")
    c = h.closures()
    h.run(0.5)
    assert 0.1 < c[0] < 0.95 and h.closures() == pytest.approx(c, abs=0.02)
    h.close()


def test_estop_stops_fingers_within_one_step():
    h = hand()
    send(h, "SP", "close")
    h.run(0.2)
    h.estop(Estop(t_ns=h.now_ns, engaged=True), h.now_ns)
    h.run(h.dt)
    assert np.array_equal(h.goal, h.cmd)
    c = h.closures()
    h.run(0.5)
    assert h.closures() == pytest.approx(c, abs=0.02) and max(c) < 0.9
    assert send(h, "SP", "open") == []  # latched
    h.close()


def test_hand_refuses_arm_commands():
    h = hand()
    out = send(h, "PG", "pick", object_id="cube")
    assert out[0].event == "cmd_rejected"
    h.close()


def test_hand_physics_is_deterministic_for_a_command_sequence():
    def run() -> np.ndarray:
        h = hand("hand_object.yaml")
        hold(h, [1, 0.5, 1, 1], seconds=0.6)
        hold(h, [0.2, 1, 0, 1], seconds=0.4)
        out = np.concatenate([h.joint_angles(), h.world.p.getBasePositionAndOrientation(h.world.body["block"])[0]])
        h.close()
        return out
    assert np.array_equal(run(), run())


def test_bad_force_limit_in_the_world_file_is_named(tmp_path):
    bad = tmp_path / "h.yaml"
    bad.write_text("kind: hand\nground: false\nhand: {force_limit_n: -1}\n")
    with pytest.raises(WorldError, match=r"h.yaml:3: hand.force_limit_n: -1 out of range \[0.1, 100.0\]"):
        HandCore("bad", str(bad))
