"""The arm's physics: a Franka Panda in its own PyBullet DIRECT client, stepped at 240 Hz.

The controller holds two joint vectors: ``q_goal`` (what IK asked for) and
``q_cmd`` (what the motors are told), and moves ``q_cmd`` toward ``q_goal`` by at
most ``max_joint_speed * dt`` per step, so every motion, whoever asked for it,
respects the joint speed limit. IK is solved only when a target changes (or at
``IK_PERIOD_STEPS`` while a Cartesian move is in progress), never per step.

A goal may also be a sample of a desired trajectory (joint mimicry, seed 001 §II:
angles with their desired speed and acceleration): ``follow`` sets it, and the goal
then moves on at that speed and acceleration (capped at the joints' limits) for up to
``FOLLOW_S`` or until the next sample, while the profile tracks it with the goal's
speed as feed-forward. When the trajectory is within the limits, ``q_cmd``,
``qd_cmd`` and ``qdd_cmd`` (what the controller is given, either controller of
arm_control.py) are the trajectory's own position, speed and acceleration.

The end effector is the world's choice: the Panda's parallel gripper, or the
five-fingered hand mounted on its flange (arm_hand_urdf.py). Either way
``ee_pose`` is the tool frame {T} (seed 002) and ``set_gripper`` closes it 0..1.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p

from .arm_control import JointDrive
from .arm_hand_urdf import FINGER_WRAP_RAD, HAND_PREFIX, TOOL_LINK, hand_on_arm
from .arm_world import DEXTEROUS_HAND, ArmWorld

DT = 1.0 / 240.0
ARM_JOINTS = tuple(range(7))
GRIPPER_JOINTS = ("panda_finger_joint1", "panda_finger_joint2")
GRIPPER_EE_LINK = "panda_grasptarget"  # between the finger pads
HAND_JOINTS = tuple(HAND_PREFIX + n for n in ("f1_index_joint", "f2_middle_joint", "f3_thumb_joint",
                                              "f4_ring_joint", "f5_little_joint"))
FINGER_TRAVEL = 0.04  # m per finger: 0 closed, 0.04 open (0.08 m between the pads)
HAND_CLOSED_RAD = FINGER_WRAP_RAD  # each finger of the arm's hand curls 0 .. this (the thumb stops at its own limit)
# N m per hand finger. At 2 N m (hand.urdf's effort limit) the four curled fingers pulled a held
# bottle into the palm with 120-190 N, 1 mm deep: turning the wrist squeezed it out like a pip,
# and opening the hand kicked it over. At 1 N m the palm presses it with about half that, still
# far above what the 0.15 kg bottle needs.
HAND_FINGER_FORCE = 1.0
GRIP_FRICTION = 1.5  # lateral friction of what grips: the fingers (pads or hand) and the hand's palm (skin)
# A hand finger's commanded angle moves this fast (rad/s: open to closed in 1 s). Driven by its
# effort limit alone, a light finger snapped open in under 0.1 s and threw a bottle it was curled
# beside 2.4 m; a real hand's small motors and linkages take of the order of a second.
HAND_FINGER_SPEED = FINGER_WRAP_RAD / 1.0
ARM_FORCES = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
FINGER_FORCE = 40.0  # N per finger: squeezes without crushing the physics
MAX_JOINT_ACC = 6.0  # rad/s^2
IK_PERIOD_STEPS = 12  # 20 Hz re-solves while a Cartesian move runs
FOLLOW_S = 0.1  # s: a followed goal moves on for at most this long after its sample (3 frames at 30 fps)


def down_orientation(yaw: float) -> tuple[float, ...]:
    """Gripper pointing down, its closing axis turned by ``yaw`` about z."""
    return p.getQuaternionFromEuler((math.pi, 0.0, yaw))


class ArmSim:
    def __init__(self, world: ArmWorld, max_joint_speed: float = 1.5, control: str = "position"):
        self.world = world
        self.max_joint_speed = max_joint_speed
        self.client = world.world.p._client
        p.setTimeStep(DT, physicsClientId=self.client)
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=self.client)
        self.hand = world.end_effector == DEXTEROUS_HAND
        urdf = hand_on_arm(world.urdf) if self.hand else world.urdf
        self.robot = p.loadURDF(urdf, world.base, useFixedBase=True,
                                flags=p.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT, physicsClientId=self.client)
        n = p.getNumJoints(self.robot, physicsClientId=self.client)
        joint_info = [p.getJointInfo(self.robot, j, physicsClientId=self.client) for j in range(n)]
        joint_of = {i[1].decode(): i[0] for i in joint_info}
        link_of = {i[12].decode(): i[0] for i in joint_info}
        self.ee_link = link_of[TOOL_LINK if self.hand else GRIPPER_EE_LINK]
        self.finger_joints = tuple(joint_of[j] for j in (HAND_JOINTS if self.hand else GRIPPER_JOINTS))
        bodies = world.world.body
        self.objects = {o.id: bodies[o.id] for o in world.objects}
        self.body_names = dict(world.world.names)
        for body in self.objects.values():  # a little spin friction: held objects do not pivot
            p.changeDynamics(body, -1, spinningFriction=0.001, physicsClientId=self.client)
        info = [p.getJointInfo(self.robot, j, physicsClientId=self.client) for j in ARM_JOINTS]
        self.q_lo = np.array([i[8] for i in info])
        self.q_hi = np.array([i[9] for i in info])
        # null-space IK needs its four lists over every movable joint (the arm's, then the
        # fingers'), else PyBullet quietly solves without them and the wrist winds up
        self.movable = tuple(i[0] for i in joint_info if i[2] != p.JOINT_FIXED)
        if self.movable[:7] != ARM_JOINTS:
            raise ValueError(f"{world.urdf}: robot.urdf: the arm's joints must be its first seven movable joints "
                             f"(0-6); its movable joints are {list(self.movable)}")
        self.dof_lo = [i[8] for i in joint_info if i[2] != p.JOINT_FIXED]
        self.dof_hi = [i[9] for i in joint_info if i[2] != p.JOINT_FIXED]
        # the hand's palm grips as its fingers do: at the default 0.5 a bottle pressed into it slid out
        palm = (link_of[HAND_PREFIX + "palm"],) if self.hand else ()
        for f in self.finger_joints + palm:
            p.changeDynamics(self.robot, f, lateralFriction=GRIP_FRICTION, spinningFriction=0.01,
                             physicsClientId=self.client)
        if not self.hand:
            # The Panda's fingers are coupled: a gear constraint keeps them symmetric, so a
            # squeezed object stays centred instead of the pair drifting to one side.
            gear = p.createConstraint(self.robot, self.finger_joints[0], self.robot, self.finger_joints[1],
                                      p.JOINT_GEAR, (1, 0, 0), (0, 0, 0), (0, 0, 0), physicsClientId=self.client)
            p.changeConstraint(gear, gearRatio=-1, erp=0.1, maxForce=50, physicsClientId=self.client)
        self.place_arm(np.array(world.home))
        self.drive = JointDrive(self.robot, self.client, ARM_JOINTS, ARM_FORCES, control, dt=DT)
        self.finger_speed = HAND_FINGER_SPEED if self.hand else math.inf   # the gripper's pads: as they are driven
        self.set_gripper(0.0)
        self.finger_cmd = list(self.finger_goal)
        for f, q in zip(self.finger_joints, self.finger_goal):
            p.resetJointState(self.robot, f, q, physicsClientId=self.client)
        self.steps = 0
        self._apply_motors()

    def place_arm(self, q: np.ndarray) -> None:
        """Put the arm at joint angles ``q`` at rest, its goal and its command there too."""
        q = np.asarray(q, float)
        for j, qj in zip(ARM_JOINTS, q):
            p.resetJointState(self.robot, j, qj, physicsClientId=self.client)
        self._fixed_goal(q.copy())  # a fixed goal: no followed speed or acceleration
        self.q_cmd = q.copy()
        self.qd_cmd = np.zeros(7)  # velocity feed-forward: the rate-limited command's own speed
        self.qdd_cmd = np.zeros(7)  # and its acceleration, for sliding-mode control's q̈_d

    # -- reading -------------------------------------------------------------
    def joints(self) -> np.ndarray:
        s = p.getJointStates(self.robot, ARM_JOINTS, physicsClientId=self.client)
        return np.array([x[0] for x in s])

    def joint_speeds(self) -> np.ndarray:
        s = p.getJointStates(self.robot, ARM_JOINTS, physicsClientId=self.client)
        return np.array([x[1] for x in s])

    def fingers(self) -> tuple[float, ...]:
        s = p.getJointStates(self.robot, self.finger_joints, physicsClientId=self.client)
        return tuple(x[0] for x in s)

    def gripper_closure(self) -> float:
        if self.hand:
            return float(np.mean(self.fingers())) / HAND_CLOSED_RAD
        return 1.0 - sum(self.fingers()) / (2 * FINGER_TRAVEL)

    def ee_pose(self) -> tuple[np.ndarray, tuple[float, ...]]:
        """The tool frame {T}: position and quaternion (x, y, z, w) in the world."""
        s = p.getLinkState(self.robot, self.ee_link, computeForwardKinematics=True, physicsClientId=self.client)
        return np.array(s[4]), s[5]

    def object_position(self, oid: str) -> np.ndarray:
        pos, _ = p.getBasePositionAndOrientation(self.objects[oid], physicsClientId=self.client)
        return np.array(pos)

    def contacts(self) -> list[tuple[int, str, float]]:
        """Robot contacts as (robot link, other body's name, normal force N)."""
        out = []
        for c in p.getContactPoints(bodyA=self.robot, physicsClientId=self.client):
            if c[2] == self.robot:
                continue  # self-contact is the URDF's business
            out.append((c[3], self.body_names.get(c[2], str(c[2])), c[9]))
        return out

    def finger_contacts(self, oid: str) -> tuple[float, ...]:
        """Normal force (N) each finger presses on object ``oid``."""
        body = self.objects[oid]
        forces = []
        for f in self.finger_joints:
            cps = p.getContactPoints(bodyA=self.robot, bodyB=body, linkIndexA=f, physicsClientId=self.client)
            forces.append(sum(c[9] for c in cps))
        return tuple(forces)

    # -- commanding ------------------------------------------------------------
    def ik(self, position, orientation) -> np.ndarray:
        """Joint angles putting the tool frame at ``position`` with quaternion ``orientation``."""
        fingers = [s[0] for s in p.getJointStates(self.robot, self.movable[7:], physicsClientId=self.client)]
        sol = p.calculateInverseKinematics(
            self.robot, self.ee_link, list(position), list(orientation),
            lowerLimits=self.dof_lo, upperLimits=self.dof_hi,
            jointRanges=[hi - lo for lo, hi in zip(self.dof_lo, self.dof_hi)],
            restPoses=[*self.world.home, *fingers],
            maxNumIterations=60, residualThreshold=1e-5, physicsClientId=self.client)
        return np.clip(np.array(sol[:7]), self.q_lo, self.q_hi)

    def set_goal(self, q: np.ndarray) -> None:
        self._fixed_goal(np.clip(np.asarray(q, float), self.q_lo, self.q_hi))

    def _fixed_goal(self, q: np.ndarray) -> None:
        self.q_goal = q
        self.qd_goal, self.qdd_goal, self.follow_steps = np.zeros(7), np.zeros(7), 0

    def follow(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> None:
        """A desired trajectory's sample: the goal q moves on at speed qd and acceleration qdd
        for up to FOLLOW_S (see the module docstring)."""
        self.set_goal(q)
        self.qd_goal = np.clip(np.asarray(qd, float), -self.max_joint_speed, self.max_joint_speed)
        self.qdd_goal = np.clip(np.asarray(qdd, float), -MAX_JOINT_ACC, MAX_JOINT_ACC)
        self.follow_steps = round(FOLLOW_S / DT)

    def set_gripper(self, closure: float) -> None:
        """0 open .. 1 closed: the gripper's pads, or every finger of the hand alike."""
        c = min(1.0, max(0.0, closure))
        goal = HAND_CLOSED_RAD * c if self.hand else FINGER_TRAVEL * (1.0 - c)
        self.finger_goal = [goal] * len(self.finger_joints)

    def halt_motion(self) -> None:
        """Stop at once: the rate-limited command stops where it is (no sag: the
        motors keep holding that command, not the measured, gravity-loaded joints)."""
        self._fixed_goal(self.q_cmd.copy())
        self.qd_cmd = np.zeros(7)
        self.qdd_cmd = np.zeros(7)

    def _move_goal(self) -> None:
        """A followed goal one step on, no faster than the joints may go nor than they can still
        stop at the limit ahead; at the end of FOLLOW_S it stops."""
        self.follow_steps -= 1
        qd = self.qd_goal + self.qdd_goal * DT
        room = np.where(qd > 0, self.q_hi - self.q_goal, self.q_goal - self.q_lo)
        cap = np.minimum(self.max_joint_speed, np.sqrt(2 * MAX_JOINT_ACC * room))
        self.qd_goal = np.clip(qd, -cap, cap)
        self.q_goal = np.clip(self.q_goal + self.qd_goal * DT, self.q_lo, self.q_hi)
        if self.follow_steps == 0:
            self.qd_goal, self.qdd_goal = np.zeros(7), np.zeros(7)

    def step(self) -> None:
        # Per-joint trapezoid: the speed that can still stop at the goal (plus the goal's own
        # speed, when it moves), capped at the limit, reached at no more than MAX_JOINT_ACC, so
        # the motors never see a step to follow.
        err = self.q_goal - self.q_cmd
        v_stop = np.sqrt(2 * MAX_JOINT_ACC * np.abs(err))
        v_want = np.clip(self.qd_goal + np.sign(err) * np.minimum(v_stop, np.abs(err) / DT),
                         -self.max_joint_speed, self.max_joint_speed)
        dv = np.clip(v_want - self.qd_cmd, -MAX_JOINT_ACC * DT, MAX_JOINT_ACC * DT)
        self.qdd_cmd = dv / DT
        self.qd_cmd = self.qd_cmd + dv
        self.q_cmd = self.q_cmd + self.qd_cmd * DT
        if self.follow_steps > 0:  # the goal moves on to where the trajectory is at the step's end
            self._move_goal()
        most = self.finger_speed * DT
        self.finger_cmd = [g if abs(g - c) <= most else c + math.copysign(most, g - c)
                           for c, g in zip(self.finger_cmd, self.finger_goal)]
        self._apply_motors()
        p.stepSimulation(physicsClientId=self.client)
        self.steps += 1

    def _apply_motors(self) -> None:
        self.drive.apply(self.q_cmd, self.qd_cmd, self.qdd_cmd)
        force = HAND_FINGER_FORCE if self.hand else FINGER_FORCE
        p.setJointMotorControlArray(self.robot, self.finger_joints, p.POSITION_CONTROL,
                                    targetPositions=self.finger_cmd,
                                    forces=[force] * len(self.finger_joints), physicsClientId=self.client)

    def close(self) -> None:
        self.world.world.close()
