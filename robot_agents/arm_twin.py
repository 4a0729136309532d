"""The arm's kinematic twin: the same robot in a PyBullet DIRECT client of its own, beside the
world's static bodies (the table) and nothing else.

A posture is set there by ``resetJointState``, so the twin can start IK from any seed and
tell, before the real arm is sent anywhere, where a solution puts the tool and whether an arm
link would come within POSTURE_GAP_M of the table: the contact guard sees a contact from
about 4.5 mm (PyBullet's contact threshold on these shapes), and the arm tracks its goal to a
few thousandths of a radian, so a goal that near would trip it. The fingers are not checked:
how near they may go is the tool target's guard (arm.py TABLE_CLEARANCE) and the contact guard's.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

from .arm_world import ArmWorld
from .world import World

IK_ITERATIONS = 60
IK_RESIDUAL = 1e-5
POSTURE_GAP_M = 0.006  # an arm link nearer a static body than this: the posture will not do


class KinematicTwin:
    def __init__(self, world: ArmWorld, urdf: str, ee_link: int, fingers: tuple[int, ...]):
        self.world = World(replace(world.world.spec, objects=[]))   # the statics only: nothing that moves
        self.client = self.world.p._client
        self.robot = p.loadURDF(urdf, world.base, useFixedBase=True, physicsClientId=self.client)
        self.ee_link, self.fingers = ee_link, fingers
        self.statics = tuple(self.world.body.values())
        info = [p.getJointInfo(self.robot, j, physicsClientId=self.client)
                for j in range(p.getNumJoints(self.robot, physicsClientId=self.client))]
        self.link_names = {i[0]: i[12].decode() for i in info}
        self.movable = tuple(i[0] for i in info if i[2] != p.JOINT_FIXED)
        self.lo = [i[8] for i in info if i[2] != p.JOINT_FIXED]
        self.hi = [i[9] for i in info if i[2] != p.JOINT_FIXED]

    def set(self, q) -> None:
        """The posture: every movable joint (the arm's seven, then the fingers)."""
        for j, v in zip(self.movable, q):
            p.resetJointState(self.robot, j, float(v), physicsClientId=self.client)

    def solve(self, position, orientation, seed, rest, rounds: int = 1) -> np.ndarray:
        """PyBullet's null-space IK from the posture ``seed`` toward ``rest`` (both over every
        movable joint), ``rounds`` times, each from the last one's answer (PyBullet stops at
        IK_ITERATIONS): all movable joints' angles, within their limits."""
        q = np.asarray(seed, float)
        for _ in range(rounds):
            self.set(q)
            q = np.array(p.calculateInverseKinematics(
                self.robot, self.ee_link, list(position), list(orientation),
                lowerLimits=self.lo, upperLimits=self.hi, jointRanges=[h - lo for lo, h in zip(self.lo, self.hi)],
                restPoses=list(rest), maxNumIterations=IK_ITERATIONS, residualThreshold=IK_RESIDUAL,
                physicsClientId=self.client))
        return np.clip(q, self.lo, self.hi)

    def miss(self, q, position, orientation) -> tuple[float, float]:
        """How far the posture ``q`` puts the tool from the pose: (m, rad)."""
        self.set(q)
        s = p.getLinkState(self.robot, self.ee_link, computeForwardKinematics=True, physicsClientId=self.client)
        turn = (Rotation.from_quat(s[5]) * Rotation.from_quat(orientation).inv()).magnitude()
        return float(np.linalg.norm(np.array(s[4]) - np.asarray(position))), float(turn)

    def gap(self, q) -> tuple[float, str, str]:
        """(m, link, body): the posture's arm link nearest a static body, if nearer than
        POSTURE_GAP_M; else (POSTURE_GAP_M, "", "")."""
        self.set(q)
        near = (POSTURE_GAP_M, "", "")
        for body in self.statics:
            for c in p.getClosestPoints(self.robot, body, POSTURE_GAP_M, physicsClientId=self.client):
                if c[3] not in self.fingers and c[8] < near[0]:
                    near = (c[8], self.link_names.get(c[3], "base"), self.world.names[body])
        return near

    def close(self) -> None:
        self.world.close()
