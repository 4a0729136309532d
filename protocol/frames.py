"""What the angles of an ``ImuSample`` mean as a direction in a world frame.

The sleeve reports each arm link's roll, pitch and yaw in degrees: pitch positive
up from the ground plane, yaw positive counter-clockwise seen from above, from x
forward. Every service that turns those angles into a ray (the interpreter's
point-to-goal, the fleet's visualisation) uses this one definition.
"""

from __future__ import annotations

import math

import numpy as np


def direction(pitch_deg: float, yaw_deg: float) -> np.ndarray:
    """Unit vector u_h along a link with that pitch and yaw (seed 000 §IV-D)."""
    p, y = math.radians(pitch_deg), math.radians(yaw_deg)
    return np.array([math.cos(p) * math.cos(y), math.cos(p) * math.sin(y), math.sin(p)])
