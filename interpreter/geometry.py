"""Pointing and arm geometry: the ray of seed 000 §IV-D, eqs. 3-5, human-arm forward kinematics.

Angles come in degrees as the IMU reports them (pitch positive up, yaw
positive counter-clockwise seen from above); positions in metres in a
robot's world frame (x forward from the operator, z up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from protocol.frames import direction, orientation  # noqa: F401 (direction: the ray of the IMU's angles, part of the contract)


@dataclass(frozen=True)
class GroundHit:
    goal: np.ndarray | None
    reason: str = ""


def ray_ground(origin: np.ndarray, u: np.ndarray, ground_z: float, max_range_m: float) -> GroundHit:
    """Intersection x_g of the ray (x_h, u_h) with the plane z = ground_z, or why there is none."""
    height = origin[2] - ground_z
    if height <= 0.0:
        return GroundHit(None, f"shoulder is not above the ground (z {origin[2]:.2f} m)")
    if u[2] >= -1e-9:
        return GroundHit(None, "the ray does not point down at the ground")
    t = height / -u[2]  # distance along the unit ray
    if t > max_range_m:
        return GroundHit(None, f"the ray meets the ground {t:.1f} m away, beyond {max_range_m:g} m")
    goal = origin + t * u
    goal[2] = ground_z
    return GroundHit(goal)


def cosine_scores(origin: np.ndarray, u: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Seed 000 eq. 3: f(j) = (y_j - x_h) / ||y_j - x_h|| . u_h for every object j."""
    d = np.asarray(positions, float) - origin
    n = np.linalg.norm(d, axis=1)
    out = np.full(len(d), -1.0)
    ok = n > 1e-9  # an object at the shoulder has no direction
    out[ok] = (d[ok] @ u) / n[ok]
    return out


def choose_object(origin: np.ndarray, u: np.ndarray, positions: np.ndarray,
                  gamma_deg: float) -> tuple[int | None, float]:
    """Seed 000 eqs. 4-5: j* = argmax f(j), accepted only if f(j*) > cos(gamma)."""
    if len(positions) == 0:
        return None, -1.0
    f = cosine_scores(origin, u, positions)
    j = int(np.argmax(f))  # first of equal maxima: deterministic
    return (j if f[j] > math.cos(math.radians(gamma_deg)) else None), float(f[j])


def hand_position(forearm: tuple, upper_arm: tuple, link: float) -> np.ndarray:
    """Human-arm forward kinematics (seed 000 §IV-A): hand relative to the shoulder.

    Both links have length ``link`` (L~ = alpha L); each link points along its
    IMU's pitch and yaw; roll turns a link about its own axis, so it does not
    move the hand.
    """
    return link * (direction(upper_arm[1], upper_arm[2]) + direction(forearm[1], forearm[2]))


def rpy_matrix(rpy: tuple) -> np.ndarray:
    """Orientation from roll, pitch, yaw in rad (protocol.frames.orientation) as a matrix."""
    return orientation(rpy).as_matrix()


def rotvec_matrix(v: np.ndarray) -> np.ndarray:
    return Rotation.from_rotvec(v).as_matrix()


def matrix_rotvec(R: np.ndarray) -> np.ndarray:
    return Rotation.from_matrix(R).as_rotvec()
