"""Dead reckoning from wheel encoders and the IMU heading, with optional drift.

Seed 000 §V: the LANdroid "navigated only by track odometry, which caused
(growing) errors in the actual position achieved". ``scale_error`` is a
wheel-radius error (distance reads 1 + scale_error times the truth) and
``heading_drift_deg_per_m`` a gyro bias that grows with distance driven; both
are 0 by default, and the error still grows a little from wheel slip.
"""

from __future__ import annotations

import math


def wrap(a: float) -> float:
    """An angle in (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


class Odometry:
    def __init__(self, x: float, y: float, yaw: float, wheel_radius: float, track: float,
                 scale_error: float = 0.0, heading_drift_deg_per_m: float = 0.0):
        self.x, self.y, self.yaw = x, y, yaw
        self.r, self.track = wheel_radius, track
        self.scale = 1.0 + scale_error
        self.drift = math.radians(heading_drift_deg_per_m)
        self.distance = 0.0
        self.v = 0.0
        self.w = 0.0

    def update(self, w_left: float, w_right: float, imu_yaw: float, dt: float) -> None:
        """Wheel speeds (rad/s) and the IMU's heading over one step."""
        self.v = self.r * (w_left + w_right) / 2.0 * self.scale
        self.w = self.r * (w_right - w_left) / self.track
        self.distance += abs(self.v) * dt
        heading = wrap(imu_yaw + self.drift * self.distance)
        mid = wrap(self.yaw + wrap(heading - self.yaw) / 2.0)
        self.x += self.v * dt * math.cos(mid)
        self.y += self.v * dt * math.sin(mid)
        self.yaw = heading
