"""Motion primitives for the arm's procedures, as generators stepped once per control step.

A primitive sets targets on the :class:`ArmSim`, yields, and returns when its
motion is done (or raises :class:`ProcedureFailed` with the reason). The core
advances the running generator once before each physics step, so a procedure
is just a sequence of ``yield from`` primitives and its timing is in steps.
"""

from __future__ import annotations

import math
from collections.abc import Generator

import numpy as np

from .arm_sim import DT, IK_PERIOD_STEPS, ArmSim, down_orientation

Motion = Generator[None, None, object]
EE_TOL = 0.004  # m: a Cartesian move is done within this of its target
ORIENT_TOL = 0.03  # rad: and the gripper within this of its commanded orientation
SETTLED_SPEED = 0.05  # rad/s: and with every joint slower than this


class ProcedureFailed(Exception):
    """A procedure could not finish; the message is the reason."""


def steps(seconds: float) -> int:
    return max(1, int(round(seconds / DT)))


def wait(seconds: float) -> Motion:
    for _ in range(steps(seconds)):
        yield


def move_ee(sim: ArmSim, target, yaw: float, speed: float = 0.3, timeout_s: float = 8.0) -> Motion:
    """Straight-line Cartesian move of the grasp point at ``speed`` m/s, gripper down at ``yaw``.

    The waypoint slides along the line; IK is re-solved for it every IK_PERIOD_STEPS,
    and the joint speed limit in ArmSim bounds how fast the joints follow.
    """
    target = np.asarray(target, float)
    start = sim.ee_pose()[0]
    n_line = max(1, math.ceil(np.linalg.norm(target - start) / speed / DT))
    for k in range(steps(timeout_s)):
        frac = min(1.0, (k + 1) / n_line)
        if k % IK_PERIOD_STEPS == 0 or k + 1 == n_line:
            sim.set_goal(sim.ik(start + frac * (target - start), down_orientation(yaw)))
        yield
        if frac >= 1.0 and _settled(sim, target, yaw):
            return
    err = np.linalg.norm(sim.ee_pose()[0] - target)
    raise ProcedureFailed(f"could not reach {np.round(target, 3).tolist()} (still {err * 100:.1f} cm away)")


def move_joints(sim: ArmSim, q, tol: float = 0.01, timeout_s: float = 8.0) -> Motion:
    sim.set_goal(np.asarray(q, float))
    for _ in range(steps(timeout_s)):
        yield
        if np.abs(sim.joints() - sim.q_goal).max() < tol and np.abs(sim.joint_speeds()).max() < SETTLED_SPEED:
            return
    raise ProcedureFailed("joints did not reach their targets")


def gripper(sim: ArmSim, closure: float, seconds: float = 0.6) -> Motion:
    """Open or close, then give the fingers time to travel or to stall on an object."""
    sim.set_gripper(closure)
    yield from wait(seconds)


def _settled(sim: ArmSim, target: np.ndarray, yaw: float) -> bool:
    pos, orn = sim.ee_pose()
    turn = 2 * math.acos(min(1.0, abs(float(np.dot(orn, down_orientation(yaw))))))
    return (np.linalg.norm(pos - target) < EE_TOL and turn < ORIENT_TOL
            and np.abs(sim.joint_speeds()).max() < SETTLED_SPEED)
