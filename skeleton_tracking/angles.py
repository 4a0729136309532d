"""Seed 001 eqs. 1-9: the arm's joint angles from 3-D joint positions, and the mimicry core.

Positions are in the skeleton's frame, metres, y up (Kinect's; MediaPipe's y-down world
landmarks are flipped by their adapter), origin at the torso point.

- a = |wrist − elbow| (eq. 1), b = |elbow − shoulder| (eq. 2), ed = |hand − wrist| (eq. 3)
- c = |shoulder − wrist| (eq. 4), d = |hand − elbow| (eq. 5)
- j2 = acos((b² + a² − c²) / 2ab): the elbow (eq. 6), π with the arm straight
- j3 = acos((a² + ed² − d²) / 2a·ed): the wrist (eq. 7), π with the hand in line
- Tn = atan(|z_e − z_sh| / |x_e − x_sh|): shoulder abduction-adduction, the upper arm
  projected on the horizontal (x, z) plane (eq. 8)
- j1 = atan(|y_e − y_sh| / √((x_e − x_sh)² + (z_e − z_sh)²)): shoulder flexion-extension,
  the upper arm against the horizontal (eq. 9)

The paper's absolute values are kept: the angles are magnitudes in [0, π/2] (Tn, j1) and
[0, π] (j2, j3). "At each execution ... the desired speed and acceleration" are finite
differences of successive valid frames (``JointMimic``), which holds the last valid
angles, at zero speed, while tracking is lost. The four angles, in protocol.frames'
HUMAN_ARM_ANGLES order, are what an arm receives (``MM human_arm``); how they move its
joints is the arm's knowledge (robot_agents/arm.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.frames import HUMAN_ARM_ANGLES

JOINT_NAMES = ("shoulder", "elbow", "wrist", "hand", "torso")


def _dist(u: np.ndarray, v: np.ndarray) -> float:
    return float(np.linalg.norm(np.asarray(u, float) - np.asarray(v, float)))


def _acos(x: float) -> float:
    return math.acos(max(-1.0, min(1.0, x)))


def arm_angles(sh, e, w, h) -> np.ndarray:
    """(Tn, j1, j2, j3) in rad from shoulder, elbow, wrist and hand positions (eqs. 1-9)."""
    sh, e, w, h = (np.asarray(x, float) for x in (sh, e, w, h))
    a, b, ed = _dist(w, e), _dist(e, sh), _dist(h, w)  # eqs. 1-3
    c, d = _dist(sh, w), _dist(h, e)  # eqs. 4-5
    if min(a, b, ed) < 1e-9:
        raise ValueError("skeleton: two joints coincide, the angles are undefined")
    j2 = _acos((b * b + a * a - c * c) / (2 * a * b))  # eq. 6
    j3 = _acos((a * a + ed * ed - d * d) / (2 * a * ed))  # eq. 7
    dx, dy, dz = np.abs(e - sh)
    tn = math.atan2(dz, dx)  # eq. 8
    j1 = math.atan2(dy, math.hypot(dx, dz))  # eq. 9
    return np.array([tn, j1, j2, j3])


@dataclass(frozen=True)
class Desired:
    """One desired joint trajectory sample: angles, speeds, accelerations (rad, /s, /s²)."""
    t_s: float
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tracked: bool


class JointMimic:
    """MM joint mimicry: each frame's angles, with desired speed and acceleration by finite
    differences; a lost frame (None) holds the last valid angles at zero speed. Pure: time
    is the frame's own."""

    def __init__(self):
        self.last: Desired | None = None
        self.lost_frames = 0

    def step(self, t_s: float, joints: dict[str, np.ndarray] | None) -> Desired | None:
        if joints is None:
            self.lost_frames += 1
            if self.last is None:
                return None
            z = np.zeros(len(HUMAN_ARM_ANGLES))
            self.last = Desired(t_s, self.last.q, z, z, tracked=False)
            return self.last
        q = arm_angles(joints["shoulder"], joints["elbow"], joints["wrist"], joints["hand"])
        prev = self.last
        if prev is None or not prev.tracked or t_s <= prev.t_s:
            z = np.zeros(len(q))
            out = Desired(t_s, q, z, z, tracked=True)
        else:
            dt = t_s - prev.t_s
            qd = (q - prev.q) / dt
            out = Desired(t_s, q, qd, (qd - prev.qd) / dt, tracked=True)
        self.last = out
        return out

