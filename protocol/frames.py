"""What the angles of an ``ImuSample`` and of a ``RobotState`` pose mean in a world frame.

The sleeve reports each arm link's roll, pitch and yaw in degrees: pitch positive
up from the ground plane, yaw positive counter-clockwise seen from above, from x
forward. Every service that turns those angles into a ray (the interpreter's
point-to-goal, the fleet's visualisation) uses this one definition. A robot's pose
is x, y, z and roll, pitch, yaw in radians, R = Rz(yaw) Ry(pitch) Rx(roll)
(``orientation``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation


def direction(pitch_deg: float, yaw_deg: float) -> np.ndarray:
    """Unit vector u_h along a link with that pitch and yaw (seed 000 §IV-D)."""
    p, y = math.radians(pitch_deg), math.radians(yaw_deg)
    return np.array([math.cos(p) * math.cos(y), math.cos(p) * math.sin(y), math.sin(p)])


def orientation(rpy) -> Rotation:
    """A pose's orientation from its roll, pitch, yaw in rad: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return Rotation.from_euler("ZYX", [rpy[2], rpy[1], rpy[0]])
