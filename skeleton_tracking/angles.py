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
angles, at zero speed, while tracking is lost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

JOINT_NAMES = ("shoulder", "elbow", "wrist", "hand", "torso")
ANGLE_NAMES = ("Tn", "j1", "j2", "j3")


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
            z = np.zeros(len(ANGLE_NAMES))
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


# The Panda's joints each seed 001 angle drives (MM joint mimicry), and how: joint index,
# sign, offset (rad). The human elbow's interior angle j2 (π straight) bends joint 4, whose
# range is -3.07..-0.07; the wrist j3 bends joint 6 about its home.
ARM_MAP = {"Tn": (0, 1.0, 0.0), "j1": (1, -1.0, 0.0), "j2": (3, 1.0, -math.pi), "j3": (5, -1.0, math.pi + 1.8)}


def arm_joint_targets(q: np.ndarray, home: np.ndarray) -> np.ndarray:
    """The Panda's 7 joint targets: home, with the mapped joints set from (Tn, j1, j2, j3)."""
    out = np.array(home, float)
    for name, angle in zip(ANGLE_NAMES, q):
        joint, sign, offset = ARM_MAP[name]
        out[joint] = sign * angle + offset
    return out
