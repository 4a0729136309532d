"""The arm keeps out of the posture that stalled the dexterous-hand trials (issue 15): an IK
target whose plain solution puts a link on the table is solved again from other seeds and rest
poses, or the move is refused with the reason."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from scipy.spatial.transform import Rotation

from robot_agents.arm import ArmCore
from robot_agents.arm_sim import ARM_JOINTS, IK_TOL, Unreachable
from sim_operator.core import SIDE_GRASP_R
from tests.robot_agents.arm_helpers import T0, named, send

# fsm-frames task 3 (Hybrid_All, seed 0) before issue 15: after the long turns the arm stretched
# out, shoulder forward, elbow straight, its forearm (panda_link5) on the table top
STALL = (1.009, 1.625, -0.725, -0.583, -0.995, 0.87, 1.015)
SIDE_APPROACH = (0.60, 0.315, 0.05)   # where the side grasp goes in beside the bottle (sim_operator side_grasp)
TURNED = Rotation.from_rotvec((1.08, 0.0, 0.0))   # the tool as that trial had turned it when it stalled


@pytest.fixture
def hand_arm():
    core = ArmCore("arm-test", "table_hand.yaml")
    core.now_ns = T0
    put(core, STALL)
    yield core
    core.close()


def put(core: ArmCore, q) -> None:
    """Set the arm's joints outright (the test's set-up and its measuring posture)."""
    for j, v in zip(ARM_JOINTS, q):
        p.resetJointState(core.sim.robot, j, float(v), physicsClientId=core.sim.client)


def table_gap(core: ArmCore, q) -> float:
    """Signed distance (m) from the arm's nearest link to the table with the arm at q: below 0, a link
    is inside the table, under its top. Measured on the arm's own body in the world."""
    put(core, q)
    table = core.sim.world.world.body[core.world.table]
    points = p.getClosestPoints(core.sim.robot, table, 0.1, physicsClientId=core.sim.client)
    return min((c[8] for c in points), default=0.1)


def tool_miss(core: ArmCore, q, position, orientation: Rotation) -> tuple[float, float]:
    put(core, q)
    pos, orn = core.sim.ee_pose()
    return float(np.linalg.norm(pos - np.array(position))), (Rotation.from_quat(orn) * orientation.inv()).magnitude()


def plain_ik(core: ArmCore, position, orientation: Rotation) -> np.ndarray:
    """The IK before issue 15: PyBullet's, from the current joints, the null space pulled toward home."""
    here = [s[0] for s in p.getJointStates(core.sim.robot, core.sim.movable, physicsClientId=core.sim.client)]
    return core.sim.twin.solve(position, orientation.as_quat(), here, [*core.world.home, *here[7:]])[:7]


def test_from_the_stall_posture_ik_finds_the_side_grasp_clear_of_the_table(hand_arm):
    plain = plain_ik(hand_arm, SIDE_APPROACH, SIDE_GRASP_R)
    put(hand_arm, STALL)
    q = hand_arm.sim.ik(SIDE_APPROACH, SIDE_GRASP_R.as_quat())
    assert table_gap(hand_arm, plain) < 0.0              # the plain solution: a link inside the table
    assert table_gap(hand_arm, q) > 0.0                  # the new one: every link above it
    miss_m, miss_rad = tool_miss(hand_arm, q, SIDE_APPROACH, SIDE_GRASP_R)
    assert miss_m < IK_TOL[0] and miss_rad < IK_TOL[1]   # and the tool at the pose


def test_a_pose_reached_only_through_the_table_is_refused_with_the_reason(hand_arm):
    target = (0.60, 0.235, 0.05)
    assert table_gap(hand_arm, plain_ik(hand_arm, target, TURNED)) < -0.05
    put(hand_arm, STALL)
    with pytest.raises(Unreachable, match=r"^posture: the tool at \[0\.6, 0\.235, 0\.05\] would put panda_link\d into the table, "
                                        r"and no posture clear of it reaches there$"):
        hand_arm.sim.ik(target, TURNED.as_quat())


def test_the_core_refuses_that_move_and_keeps_its_target(hand_arm):
    hand_arm.run(0.05)
    start = hand_arm.sim.ee_pose()[0]
    hand_arm.ee_target, hand_arm.ee_orn = start, TURNED
    events = send(hand_arm, "FSM", "delta", dp=tuple(np.subtract((0.60, 0.235, 0.05), start)), drot=(0.0, 0.0, 0.0))
    [refused] = named(events, "cmd_rejected")
    assert refused.detail.startswith("posture: the tool at [0.6, 0.235, 0.05] would put")
    assert np.allclose(hand_arm.ee_target, start) and hand_arm.ee_orn is TURNED
