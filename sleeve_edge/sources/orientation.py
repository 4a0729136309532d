"""Arm angles from an accelerometer: roll and pitch of the gravity vector (yaw is not observable)."""

from __future__ import annotations

import numpy as np


def accel_angles(acc: np.ndarray) -> np.ndarray:
    """(n, 3) accelerations in the sensor frame -> (n, 3) roll, pitch, yaw in degrees (yaw 0).

    Roll = atan2(a_y, a_z), pitch = atan2(-a_x, sqrt(a_y^2 + a_z^2)): the standard tilt of a
    sensor at rest, where the only acceleration it feels is gravity.
    """
    a = np.asarray(acc, dtype=np.float64)
    roll = np.degrees(np.arctan2(a[:, 1], a[:, 2]))
    pitch = np.degrees(np.arctan2(-a[:, 0], np.hypot(a[:, 1], a[:, 2])))
    return np.column_stack((roll, pitch, np.zeros(len(a))))
