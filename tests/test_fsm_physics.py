"""Seed 002 in real physics: every FSM gesture G1-G12 moves, turns or works the Panda as the
paper's tables say, for the gripper ({C} rotation) and the dexterous hand on the flange
({T} rotation), and the discrete comparison methods move in their own frames.

The interpreter's pure core and the arm's pure core run in one process on one synthetic
clock: decisions every 50 ms, the arm's PyBullet world stepped in between, its state fed
back (the tool frame R_TB the {T} frame needs). Each axis is checked on its own, so an arm
that dropped any rotation or translation axis fails here.
"""

from __future__ import annotations

from dataclasses import replace

import msgspec
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from interpreter.config import load_config
from interpreter.core import Interpreter
from interpreter.fsm import misalignment_deg
from robot_agents.arm import ArmCore
from tests.interpreter.interp_stream import seg, stream

ROBOT = "arm1"
SET = "arm1_fsm"
CFG = load_config()
ROLE_GESTURE = {role: g for g, role in CFG.sets[SET].fsm.roles.items()}
R_CB = CFG.sets[SET].fsm.R_BC.T                           # {C} -> {B} of the shipped camera
AXIS = {"G1": (0, 1), "G2": (0, -1), "G3": (1, 1), "G4": (1, -1), "G5": (2, 1), "G6": (2, -1),
        "G7": (2, 1), "G8": (2, -1)}                      # seed 002 Figs. 3-4: role -> axis, sign
TRANSLATION_ROLES = ("G1", "G2", "G3", "G4", "G5", "G6")
ROTATION_ROLES = ("G1", "G2", "G3", "G4", "G7", "G8")


class Rig:
    """Interpreter core + arm core on one clock."""

    def __init__(self, world: str = "table.yaml", **fsm_changes):
        cs = CFG.sets[SET]
        sets = {**CFG.sets, SET: replace(cs, fsm=msgspec.structs.replace(cs.fsm, **fsm_changes))}
        self.core = Interpreter(replace(CFG, sets=sets, initial_set=SET))
        self.arm = ArmCore(ROBOT, world)
        self.t0 = 1_000_000_000_000
        self.arm.now_ns = self.t0
        self.arm.run(0.3)
        self.core.step(self.arm.state(), ROBOT)
        self.t = self.arm.now_ns

    def hold(self, *segments: dict) -> None:
        for msg in stream(list(segments), t0=self.t):
            if msg.t_ns > self.arm.now_ns:
                self.arm.run((msg.t_ns - self.arm.now_ns) / 1e9)
                self.core.step(self.arm.state(), ROBOT)
            for (kind, _target), out in self.core.step(msg):
                if kind == "cmd":
                    self.arm.handle(out, self.arm.now_ns)
        self.t = self.t + sum(s["ms"] for s in segments) * 1_000_000

    def gesture(self, role: str, ms: int) -> None:
        self.hold(seg(ROLE_GESTURE[role], ms), seg("rest", 100))

    def settle(self, s: float = 0.4) -> None:
        self.arm.run(s)
        self.t = self.arm.now_ns

    def pose(self) -> tuple[np.ndarray, Rotation]:
        pos, quat = self.arm.sim.ee_pose()
        return np.array(pos), Rotation.from_quat(quat)

    def close(self) -> None:
        self.arm.close()


def unit(role: str) -> np.ndarray:
    axis, sign = AXIS[role]
    e = np.zeros(3)
    e[axis] = sign
    return e


def moved_by(rig: Rig, role: str, ms: int = 1500) -> tuple[np.ndarray, np.ndarray, Rotation]:
    """(displacement, rotation vector in {B}, start orientation) over one held gesture."""
    p0, r0 = rig.pose()
    rig.gesture(role, ms)
    rig.settle()
    p1, r1 = rig.pose()
    return p1 - p0, (r1 * r0.inv()).as_rotvec(), r0


@pytest.fixture
def rig():
    made = []

    def make(*a, **kw) -> Rig:
        made.append(Rig(*a, **kw))
        return made[-1]
    yield make
    for r in made:
        r.close()


@pytest.mark.parametrize("role", TRANSLATION_ROLES)
def test_translation_gestures_move_along_the_camera_axes(rig, role):
    """Seed 002 Fig. 3: G1/G2 x_C, G3/G4 y_C, G5/G6 z_C (fine translation, the Idle default)."""
    r = rig()
    d, w, _ = moved_by(r, role)
    want = R_CB @ unit(role)
    along = float(d @ want)
    assert along > 0.015, (role, d)                       # 0.02 m/s for about 1.35 s
    assert np.linalg.norm(d - along * want) < 0.004, (role, d)
    assert np.linalg.norm(w) < 0.02                       # translation does not turn the gripper


@pytest.mark.parametrize("role", ROTATION_ROLES)
def test_rotation_gestures_turn_the_gripper_about_the_camera_axes(rig, role):
    """Seed 002 Fig. 4 with a gripper ({C}): G1/G2 about x_C, G3/G4 about y_C, G7/G8 about z_C."""
    r = rig()
    r.gesture("G10", 200)                                 # Idle: translation -> rotation
    assert r.core.fsm.mode.motion == "rotation"
    d, w, _ = moved_by(r, role, 2000)
    want = R_CB @ unit(role)
    about = float(w @ want)
    assert about > 0.1, (role, w)                         # 0.08 rad/s for about 1.85 s
    assert np.linalg.norm(w - about * want) < 0.02, (role, w)
    assert np.linalg.norm(d) < 0.005                      # the tool frame turns in place


@pytest.mark.parametrize("role", ROTATION_ROLES)
def test_dexterous_hand_on_the_flange_turns_about_its_own_tool_axes(rig, role):
    """Seed 002 §2.2.3: a dexterous hand's rotation is bound to {T}: R_TB <- R_TB dR_T."""
    r = rig("table_hand.yaml", end_effector="dexterous_hand")
    r.gesture("G10", 200)
    d, w, r0 = moved_by(r, role, 2000)
    want = r0.as_matrix() @ unit(role)                    # the tool's own axis, in {B}
    about = float(w @ want)
    assert about > 0.1, (role, w)
    assert np.linalg.norm(w - about * want) < 0.02, (role, w)
    camera_axis = R_CB @ unit(role)
    assert abs(float(want @ camera_axis)) < 0.8           # {T} is not {C} here: the test tells them apart
    assert r.core.status()["fsm"]["misalignment_deg"]["rotation"] == 0.0


def test_g9_pauses_sustained_coarse_motion(rig):
    r = rig()
    r.gesture("G11", 200)                                 # coarse
    r.gesture("G1", 200)                                  # Idle -> Translate: one step on +x_C
    p0, _ = r.pose()
    r.hold(seg("rest", 1000))                             # coarse motion is sustained without holding
    p1, _ = r.pose()
    assert float((p1 - p0) @ (R_CB @ unit("G1"))) > 0.01
    r.gesture("G9", 200)                                  # pause: back to Idle
    assert r.core.fsm.mode.state == "Idle"
    r.settle()
    p2, _ = r.pose()
    r.hold(seg("rest", 1000))
    assert np.linalg.norm(r.pose()[0] - p2) < 0.002


def test_g11_coarse_repeats_speed_up_and_the_reverse_slows_down(rig):
    r = rig()
    r.gesture("G11", 200)
    r.gesture("G5", 200)                                  # one step on +z_C
    def speed() -> float:
        p0, _ = r.pose()
        r.hold(seg("rest", 500))
        return float((r.pose()[0] - p0) @ (R_CB @ unit("G5"))) / 0.5
    v1 = speed()
    r.gesture("G5", 200)                                  # again: two steps
    v2 = speed()
    r.gesture("G6", 200)                                  # the reverse: back to one
    v3 = speed()
    assert v2 == pytest.approx(2 * v1, rel=0.25) and v3 == pytest.approx(v1, rel=0.25), (v1, v2, v3)


def test_g12_closes_and_opens_the_gripper(rig):
    r = rig()
    r.gesture("G12", 200)
    r.settle(1.0)
    assert r.arm.sim.gripper_closure() > 0.9
    r.gesture("G12", 200)
    r.settle(1.0)
    assert r.arm.sim.gripper_closure() < 0.1


def test_g12_closes_and_opens_the_dexterous_hand(rig):
    r = rig("table_hand.yaml", end_effector="dexterous_hand")
    r.gesture("G12", 200)
    r.settle(1.0)
    assert r.arm.sim.gripper_closure() > 0.9 and r.arm.state().extra["end_effector"] == "dexterous_hand"
    r.gesture("G12", 200)
    r.settle(1.0)
    assert r.arm.sim.gripper_closure() < 0.1


def test_the_hands_fingers_take_a_second_to_close_and_to_open():
    """A hand's fingers move at HAND_FINGER_SPEED (open to closed in 1 s), not as fast as their
    effort limit throws them, which swept a bottle off the table; the gripper's pads are as fast
    as they are driven."""
    from robot_agents.arm_sim import DT
    hand_arm = ArmCore(ROBOT, "table_hand.yaml")
    hand = hand_arm.sim
    try:
        closure = []
        for goal in (1.0, 0.0):
            hand.set_gripper(goal)
            for _ in range(round(1.4 / DT)):
                hand.step()
                closure.append(hand.gripper_closure())
        at = {s: closure[round(s / DT) - 1] for s in (0.25, 0.5, 1.4, 1.65, 2.8)}
        assert 0.15 < at[0.25] < 0.35 and 0.4 < at[0.5] < 0.6 and at[1.4] > 0.9, at    # closing
        assert 0.65 < at[1.65] < 0.85 and at[2.8] < 0.05, at                            # opening
    finally:
        hand_arm.close()
    pads_arm = ArmCore(ROBOT, "table.yaml")
    pads = pads_arm.sim
    try:
        pads.set_gripper(1.0)
        for _ in range(round(0.25 / DT)):
            pads.step()
        assert pads.gripper_closure() > 0.9
    finally:
        pads_arm.close()


def test_the_hand_holds_a_bottle_against_its_palm_without_crushing_it_through_a_turn():
    """The arm's hand closed round the bottle from the side presses it into the palm with tens of
    newtons, not the 120-190 N that squeezed it out of the hand while the wrist turned and kicked it
    over when the hand opened; held, it is lifted and turned 30° with the tool, and it stands when
    the hand lets go (HAND_FINGER_FORCE, GRIP_FRICTION)."""
    import pybullet as pb

    from robot_agents.arm_sim import DT
    arm = ArmCore(ROBOT, "table_hand.yaml")
    sim = arm.sim
    beside = np.array([0.6, 0.8, -0.05, -2.12, -2.53, 1.77, 1.47])  # the side grasp, the bottle between the fingers

    def run(seconds):
        for _ in range(round(seconds / DT)):
            sim.step()

    def palm_n():
        fingers = set(sim.finger_joints)
        return sum(f for link, name, f in sim.contacts() if name == "bottle" and link not in fingers)

    def upright_deg():
        _, q = pb.getBasePositionAndOrientation(sim.objects["bottle"], physicsClientId=sim.client)
        return float(np.degrees(np.arccos(np.clip(Rotation.from_quat(q).apply([0, 0, 1])[2], -1, 1))))

    try:
        sim.place_arm(beside)
        run(0.5)
        sim.set_gripper(1.0)
        run(1.5)
        pos, orn = sim.ee_pose()
        sim.set_goal(sim.ik(pos + [0, 0, 0.1], orn))
        run(2.0)
        lifted, pressed = sim.object_position("bottle"), palm_n()
        pos, orn = sim.ee_pose()
        for k in range(1, 31):  # -30° about the vertical in 3 s, as at B
            sim.set_goal(sim.ik(pos, (Rotation.from_rotvec([0, 0, np.radians(-30) * k / 30])
                                      * Rotation.from_quat(orn)).as_quat()))
            run(0.1)
        run(1.0)
        turned = sim.object_position("bottle")
        pos, orn = sim.ee_pose()
        sim.set_goal(sim.ik(pos - [0, 0, 0.095], orn))
        run(2.0)
        sim.set_gripper(0.0)
        run(2.0)
        assert lifted[2] > 0.15 and turned[2] > 0.15, (lifted, turned)       # held through the lift and the turn
        assert 5.0 < pressed < 55.0, pressed                                 # a grasp, not a crush (2 N m: about 80 N)
        assert abs(sim.object_position("bottle")[2] - 0.06) < 0.005 and upright_deg() < 5.0
    finally:
        arm.close()


@pytest.mark.parametrize("method", ["Base", "Tool", "Camera", "Hybrid_Discrete"])
def test_discrete_methods_translate_in_their_own_frame_while_held(rig, method):
    """Seed 002 §3.3: Base moves along x_B, Tool along x_T, Camera and Hybrid_Discrete along x_C;
    one DOF at the fixed step, only while the gesture is held."""
    r = rig(method=method)
    assert r.core.fsm.mode.state == "Discrete"
    _, r0 = r.pose()
    frame = {"Base": np.eye(3), "Tool": r0.as_matrix(), "Camera": R_CB, "Hybrid_Discrete": R_CB}[method]
    d, _, _ = moved_by(r, "G1")
    want = frame @ unit("G1")
    along = float(d @ want)
    assert along > 0.015 and np.linalg.norm(d - along * want) < 0.004, (method, d)
    p0, _ = r.pose()
    r.hold(seg("rest", 800))                              # released: no sustained motion
    assert np.linalg.norm(r.pose()[0] - p0) < 0.002
    # M (seed 002 eq. 1): the expected motion is along the screen's x_C
    m = r.core.status()["fsm"]["misalignment_deg"]["translation"]
    assert m == pytest.approx(misalignment_deg(R_CB @ unit("G1"), want), abs=0.5)
