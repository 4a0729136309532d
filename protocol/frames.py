"""What the angles of an ``ImuSample`` and of a ``RobotState`` pose mean in a world frame.

The sleeve reports each arm link's roll, pitch and yaw in degrees: pitch positive
up from the ground plane, yaw positive counter-clockwise seen from above, from x
forward. Every service that turns those angles into a ray (the interpreter's
point-to-goal, the fleet's visualisation) uses this one definition. A robot's pose
is x, y, z and roll, pitch, yaw in radians, R = Rz(yaw) Ry(pitch) Rx(roll)
(``orientation``).

A person's arm as a mimicking robot receives it (``MM human_arm``) is seed 001's four
joint angles in rad, in the order of ``HUMAN_ARM_ANGLES``: Tn the shoulder's
abduction-adduction (eq. 8) and j1 its flexion-extension (eq. 9), magnitudes in
[0, π/2]; j2 the elbow's interior angle (eq. 6) and j3 the wrist's (eq. 7), in [0, π],
π with the arm straight and the hand in line.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

HUMAN_ARM_ANGLES = ("Tn", "j1", "j2", "j3")


def direction(pitch_deg: float, yaw_deg: float) -> np.ndarray:
    """Unit vector u_h along a link with that pitch and yaw (seed 000 §IV-D)."""
    p, y = math.radians(pitch_deg), math.radians(yaw_deg)
    return np.array([math.cos(p) * math.cos(y), math.cos(p) * math.sin(y), math.sin(p)])


def orientation(rpy) -> Rotation:
    """A pose's orientation from its roll, pitch, yaw in rad: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return Rotation.from_euler("ZYX", [rpy[2], rpy[1], rpy[0]])
