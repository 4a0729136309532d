"""The arm in real physics: scan, pick, put down, guards, deadman, e-stop, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from protocol.messages import Estop
from robot_agents.arm import ArmCore
from robot_agents.world import WORLDS_DIR, WorldError
from tests.robot_agents.arm_helpers import T0, named, run_until, send

IDS = ("block", "can", "cube")


def scanned_arm() -> ArmCore:
    arm = ArmCore("arm-test")
    arm.now_ns = T0
    arm.run(0.2)
    send(arm, "SP", "scan")
    run_until(arm, ("procedure_done",), 5)
    return arm


@pytest.fixture(scope="module")
def arm():
    core = scanned_arm()
    yield core
    core.close()


def test_scan_finds_the_three_objects_within_2cm():
    arm = scanned_arm()
    msg = arm.perception(arm.now_ns)
    assert msg is not None and sorted(o["id"] for o in msg.objects) == list(IDS)
    for o in msg.objects:
        err = np.linalg.norm(np.array(o["position"]) - arm.sim.object_position(o["id"]))
        assert err < 0.02, (o["id"], err)
        true_size = next(s.size for s in arm.world.objects if s.id == o["id"])
        assert np.abs(np.array(o["size"]) - true_size).max() < 0.02
    assert arm.perception(arm.now_ns) is None  # published once
    arm.close()


@pytest.mark.parametrize("oid", IDS)
def test_pick_lifts_holds_and_put_down_lands_within_3cm(arm, oid):
    rest = arm.sim.object_position(oid)
    send(arm, "PG", "pick", object_id=oid)
    events = run_until(arm, ("procedure_done", "procedure_failed"), 20)
    results = named(events, "grasp_result")
    assert results and results[-1].data["success"], [e.detail for e in events]
    assert results[-1].data["lift_m"] >= 0.05
    assert arm.sim.object_position(oid)[2] - rest[2] >= 0.05  # still up after the 2 s hold
    assert min(arm.sim.finger_contacts(oid)) > 0.1  # between both fingers
    assert arm.state().extra["grasp_force_n"] > 1.0
    send(arm, "SP", "put_down")
    events = run_until(arm, ("procedure_done", "procedure_failed"), 20)
    placed = named(events, "placed")
    assert placed, [e.detail for e in events]
    landed = arm.sim.object_position(oid)
    assert np.linalg.norm(landed[:2] - rest[:2]) < 0.03
    assert abs(landed[2] - rest[2]) < 0.005  # standing on the table again


def test_put_down_at_a_commanded_spot(arm):
    send(arm, "PG", "pick", object_id="cube")
    run_until(arm, ("procedure_done", "procedure_failed"), 20)
    assert arm.held is not None
    spot = (0.45, -0.08, 0.0)
    send(arm, "SP", "put_down", position=list(spot))
    events = run_until(arm, ("procedure_done", "procedure_failed"), 20)
    assert named(events, "placed") and arm.held is None
    assert np.linalg.norm(arm.sim.object_position("cube")[:2] - spot[:2]) < 0.03


def test_workspace_and_table_guards_reject_targets(arm):
    before = arm.sim.q_goal.copy()
    out = send(arm, "MM", "ee", position=[1.2, 0.0, 0.2])
    assert [e.event for e in out] == ["cmd_rejected"] and "workspace" in out[0].detail
    out = send(arm, "MM", "ee", position=[0.5, 0.0, 0.002])
    assert [e.event for e in out] == ["cmd_rejected"] and "table" in out[0].detail
    assert np.array_equal(arm.sim.q_goal, before)
    assert arm.gate.counters.rejected >= 2


def test_pick_unknown_object_is_refused(arm):
    out = send(arm, "PG", "pick", object_id="teapot")
    assert out[0].event == "cmd_rejected" and "teapot" in out[0].detail


def test_mm_ee_moves_then_deadman_holds():
    arm = ArmCore("arm-dm")
    arm.now_ns = T0
    target = np.array([0.45, 0.1, 0.25])
    events = []
    for _ in range(40):  # a held gesture: one command every 50 ms for 2 s
        send(arm, "MM", "ee", position=list(target))
        events += arm.run(0.05)
    assert np.linalg.norm(arm.sim.ee_pose()[0] - target) < 0.01
    send(arm, "MM", "ee", position=[0.6, -0.2, 0.3])
    events = arm.run(0.3 + 2 * arm.dt)
    assert named(events, "deadman")
    q = arm.sim.q_cmd.copy()
    arm.run(0.5)
    assert np.array_equal(arm.sim.q_cmd, q)  # the command no longer moves
    arm.close()


def test_estop_stops_a_pick_within_one_step_and_latches():
    arm = scanned_arm()
    send(arm, "PG", "pick", object_id="can")
    arm.run(1.0)
    events = arm.estop(Estop(t_ns=arm.now_ns, engaged=True, source="test"), arm.now_ns)
    assert named(events, "estop")
    events = arm.run(arm.dt)
    assert named(events, "procedure_failed") and arm.procedure is None
    assert np.array_equal(arm.sim.q_goal, arm.sim.q_cmd)  # nothing left to move toward
    assert send(arm, "SP", "home") == [] and arm.gate.counters.estop_blocked == 1
    arm.estop(Estop(t_ns=arm.now_ns, engaged=False), arm.now_ns)
    assert named(send(arm, "SP", "home"), "procedure_started")
    arm.close()


def test_physics_is_deterministic_for_a_command_sequence():
    def run() -> np.ndarray:
        a = scanned_arm()
        send(a, "PG", "pick", object_id="block")
        a.run(3.0)
        out = np.concatenate([a.sim.joints(), a.sim.object_position("block")])
        a.close()
        return out
    assert np.array_equal(run(), run())


def test_bad_world_file_names_file_and_field(tmp_path):
    bad = tmp_path / "w.yaml"
    bad.write_text((WORLDS_DIR / "table.yaml").read_text().replace("max: [0.85, 0.5, 0.7]", "max: [0.1, 0.5, 0.7]"))
    with pytest.raises(WorldError, match=r"w.yaml:\d+: workspace: min .* must be below max"):
        ArmCore("bad", str(bad))


def test_grasp_b_turns_the_wrist_a_quarter_turn():
    arm = ArmCore("arm-b")
    arm.now_ns = T0
    send(arm, "SP", "grasp_b")
    events = run_until(arm, ("procedure_done", "procedure_failed"), 5)
    assert named(events, "procedure_done") and arm.grasp_type == "grasp_b"
    yaw = arm.state().pose[5]
    assert abs(abs(yaw) - np.pi / 2) < 0.05
    arm.close()


def test_a_pick_that_cannot_lift_is_retried_once_then_fails_with_a_reason():
    arm = scanned_arm()
    body = arm.sim.objects["cube"]
    arm.world.world.p.changeDynamics(body, -1, mass=50.0)  # far beyond what the fingers can hold
    send(arm, "PG", "pick", object_id="cube")
    events = run_until(arm, ("procedure_done", "procedure_failed"), 40)
    tries = named(events, "grasp_result")
    assert [e.data["success"] for e in tries] == [False, False]
    failed = named(events, "procedure_failed")
    assert failed and "after 2 tries" in failed[0].detail and failed[0].data["reason"]
    assert arm.sim.object_position("cube")[2] < 0.03  # still on the table
    assert arm.held is None
    arm.close()


def test_unexpected_contact_halts_the_arm():
    arm = ArmCore("arm-c")
    arm.now_ns = T0
    send(arm, "MM", "ee", position=[0.45, 0.0, 0.2])
    arm.run(0.1)
    p, client = arm.world.world.p, arm.sim.client
    elbow = p.getLinkState(arm.sim.robot, 3)[4]
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.06, 0.06, 0.06])
    p.createMultiBody(0, col, -1, elbow)  # something where the elbow is
    events = arm.run(2 * arm.dt)
    tripped = named(events, "guard_tripped")
    assert tripped and tripped[0].data["guard"] == "contact" and arm.guard.startswith("contact")
    touched = tripped[0].data["touched"]  # what it touched, as data: a reader need not parse the text
    assert touched and all(f"with {t}" in tripped[0].detail for t in touched), tripped[0]
    assert arm.world.table not in touched
    assert np.array_equal(arm.sim.q_goal, arm.sim.q_cmd)
    assert client == arm.world.world.p._client
    arm.close()


def test_fsm_delta_moves_the_grasp_point_in_the_base_frame():
    arm = ArmCore("arm-f")
    arm.now_ns = T0
    start = arm.sim.ee_pose()[0]
    for _ in range(20):  # 20 small steps forward, one every 50 ms
        send(arm, "FSM", "delta", dp=[0.005, 0.0, 0.0], drot=[0.0, 0.0, 0.0])
        arm.run(0.05)
    arm.run(0.25)
    moved = arm.sim.ee_pose()[0] - start
    assert moved[0] == pytest.approx(0.1, abs=0.01) and abs(moved[1]) < 0.01 and abs(moved[2]) < 0.01
    arm.close()


def test_opening_the_gripper_on_a_held_object_lets_it_go():
    arm = scanned_arm()
    send(arm, "PG", "pick", object_id="can")
    run_until(arm, ("procedure_done", "procedure_failed"), 20)
    assert arm.held is not None
    send(arm, "MM", "gripper", closure=0.0)
    events = arm.run(1.0)
    let_go = named(events, "grasp_result")
    assert let_go and let_go[0].data["reason"] == "released" and arm.held is None
    assert arm.state().extra["grasp_force_n"] == 0.0
    assert named(send(arm, "SP", "put_down"), "cmd_rejected")
    arm.close()


def test_pick_before_any_scan_looks_first():
    arm = ArmCore("arm-l")
    arm.now_ns = T0
    send(arm, "PG", "pick", object_id="cube")
    events = run_until(arm, ("procedure_done", "procedure_failed"), 20)
    assert named(events, "grasp_result")[-1].data["success"] and arm.camera.renders == 1
    arm.close()
    arm = ArmCore("arm-l2")
    arm.now_ns = T0
    send(arm, "PG", "pick", object_id="teapot")
    events = run_until(arm, ("procedure_done", "procedure_failed"), 20)
    assert "teapot is not seen" in named(events, "procedure_failed")[0].detail
    arm.close()


def test_a_scan_while_holding_reports_only_what_is_on_the_table(arm):
    send(arm, "PG", "pick", object_id="block")
    run_until(arm, ("procedure_done", "procedure_failed"), 20)
    assert arm.held is not None
    send(arm, "SP", "scan")
    run_until(arm, ("procedure_done",), 10)
    assert sorted(o["id"] for o in arm.perception(arm.now_ns).objects) == ["can", "cube"]
    send(arm, "SP", "put_down")
    assert named(run_until(arm, ("procedure_done", "procedure_failed"), 20), "placed")


def test_pg_goal_moves_the_grasp_point_there_and_says_so():
    arm = ArmCore("arm-g")
    arm.now_ns = T0
    goal = [0.6, -0.15, 0.2]
    send(arm, "PG", "goal", position=goal)
    events = run_until(arm, ("procedure_done", "procedure_failed"), 10)
    assert named(events, "goal_reached")
    assert np.linalg.norm(arm.sim.ee_pose()[0] - goal) < 0.005
    assert named(send(arm, "VJ", "drive", linear=0.1, angular=0.0), "cmd_rejected")
    arm.close()
