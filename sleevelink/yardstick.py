"""A machine yardstick: PyBullet steps per second of one fixed world, measured now.

Plane + Husky + KUKA iiwa from pybullet_data, 240 Hz, stepped flat out in a DIRECT
client for a fixed wall time. A report that carries it beside its own timings says
how fast this machine was while they were taken (a machine several times slower,
or one shared with other work, shows it here), so runs on different machines and
under different load compare as ratios rather than absolute figures.
"""

from __future__ import annotations

import time

import pybullet as p
import pybullet_data
from pybullet_utils.bullet_client import BulletClient

WORLD = ("plane.urdf", "husky/husky.urdf", "kuka_iiwa/model.urdf")


def pybullet_steps_per_s(seconds: float = 1.0) -> float:
    """Steps per wall second of the fixed world (plane + husky + kuka), flat out."""
    c = BulletClient(connection_mode=p.DIRECT)
    try:
        c.setAdditionalSearchPath(pybullet_data.getDataPath())
        c.setGravity(0, 0, -9.81)
        c.setTimeStep(1.0 / 240.0)
        c.loadURDF(WORLD[0])
        c.loadURDF(WORLD[1], [0.0, 0.0, 0.2])
        c.loadURDF(WORLD[2], [1.5, 0.0, 0.0], useFixedBase=True)
        for _ in range(48):  # settle the contacts first
            c.stepSimulation()
        n, start = 0, time.perf_counter()
        while (elapsed := time.perf_counter() - start) < seconds:
            for _ in range(24):
                c.stepSimulation()
            n += 24
        return n / elapsed
    finally:
        c.disconnect()
