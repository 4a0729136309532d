"""The arm's pick and put-down procedures (seed 000 §V: pick what was pointed at, place it back).

Pick: open to the object's width plus a margin, come over it, descend, close,
check both fingers touch it, lift, then hold for ``HOLD_S`` checking every
step that it is still off the table and between the fingers. A failed try
is reported as a ``grasp_result`` event and retried once from a fresh scan;
a second failure raises :class:`ProcedureFailed` with the reason.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .arm_motion import Motion, ProcedureFailed, gripper, move_ee, steps, wait
from .arm_sim import FINGER_TRAVEL, ArmSim

APPROACH_DZ = 0.10  # m above the object's top before descending
LIFT_DZ = 0.15  # m the grasp point rises after closing
LIFTED_MIN = 0.05  # m the object must rise to count as picked (issue 5, Must show)
HOLD_S = 2.0
OPEN_MARGIN = 0.02  # m wider than the object when coming down over it
FINGER_HALF = (0.007, 0.012)  # m: a finger's half extent across / along its pad (Panda)
NEIGHBOUR_CLEARANCE = 0.006  # m a descending finger keeps from any other perceived object
TOUCH_N = 0.1  # N: a finger presses on the object at least this hard
TRIES = 2
PAD_DEPTH = 0.025  # m: deepest grasp below an object's top that keeps the palm off it
PLACE_CLEARANCE = 0.004  # m the object's bottom stops above the table before release


@dataclass
class Grasp:
    object_id: str
    yaw: float
    pick_spot: np.ndarray  # where the object stood (centre)
    release_closure: float  # the gripper opens only this far to let go: the neighbours stay clear
    lift_m: float = 0.0
    force_n: float = 0.0
    attempts: int = 0


def closing_width(size, yaw: float) -> float:
    """Object extent across the fingers: yaw 0 closes along world y, yaw pi/2 along x."""
    return float(size[1] if abs(np.cos(yaw)) > 0.5 else size[0])


def grasp_height(sim: ArmSim, position, size) -> float:
    """Grasp point z: the object's middle, but no deeper than PAD_DEPTH below its top
    (the palm sits 3.7 cm above the grasp point) and not so low that the finger
    tips reach the table."""
    top = position[2] + size[2] / 2
    return max(sim.world.table_top + 0.015, top - PAD_DEPTH, position[2] - 0.02)


def opening(size, yaw: float) -> float:
    return min(closing_width(size, yaw) + OPEN_MARGIN, 2 * FINGER_TRAVEL)


def fingers_clear(estimate: dict, yaw: float, others: list[dict]) -> bool:
    """Would the open fingers come down clear of every other object? (axis-aligned footprints)"""
    pos = np.asarray(estimate["position"], float)
    across = 1 if abs(np.cos(yaw)) > 0.5 else 0  # the world axis the fingers close along
    half = np.empty(2)
    half[across], half[1 - across] = FINGER_HALF
    for side in (-1, 1):
        centre = pos[:2].copy()
        centre[across] += side * (opening(estimate["size"], yaw) / 2 + FINGER_HALF[0])
        for o in others:
            gap = np.abs(centre - np.asarray(o["position"][:2])) - half - np.asarray(o["size"][:2]) / 2
            if np.all(gap < NEIGHBOUR_CLEARANCE):
                return False
    return True


def choose_yaw(estimate: dict, preferred: float, alternative: float, others: list[dict]) -> float:
    """The preferred grasp type if its fingers come down clear of the neighbours, else the
    other one (seed 000 §V: closely spaced objects); neither clear is a failure."""
    for yaw in (preferred, alternative):
        if fingers_clear(estimate, yaw, others):
            return yaw
    raise ProcedureFailed("no grasp type has room for the fingers between the neighbouring objects")


def pick(sim: ArmSim, oid: str, look: Callable[[], Motion], grasp_yaw: Callable[[dict], float],
         emit: Callable[..., None]) -> Motion:
    """``look()`` is a motion returning the object's fresh estimate (or None when unseen)."""
    reason = "it is not on the table"
    for attempt in range(1, TRIES + 1):
        estimate = yield from look()
        if estimate is None:
            raise ProcedureFailed(f"{oid} is not seen on the table (try {attempt}: {reason})")
        yaw = None
        try:
            yaw = grasp_yaw(estimate)
            grasp = yield from _try_pick(sim, oid, estimate, yaw)
        except ProcedureFailed as e:
            reason = str(e)
            emit("grasp_result", f"try {attempt} of {TRIES} failed: {reason}", object_id=oid,
                 success=False, attempt=attempt, reason=reason)
            if yaw is not None:  # back off upwards, open, before looking again
                yield from gripper(sim, 0.0, 0.4)
                hand = sim.ee_pose()[0]
                yield from move_ee(sim, (hand[0], hand[1], hand[2] + APPROACH_DZ), yaw)
            continue
        grasp.attempts = attempt
        emit("grasp_result", f"picked {oid}: lifted {grasp.lift_m * 100:.1f} cm, held {HOLD_S:.0f} s",
             object_id=oid, success=True, attempt=attempt, lift_m=round(grasp.lift_m, 4),
             grasp_force_n=round(grasp.force_n, 2))
        return grasp
    raise ProcedureFailed(f"pick {oid} failed after {TRIES} tries: {reason}")


def _try_pick(sim: ArmSim, oid: str, estimate: dict, yaw: float) -> Motion:
    pos, size = np.asarray(estimate["position"], float), np.asarray(estimate["size"], float)
    rest = sim.object_position(oid)
    z_grasp = grasp_height(sim, pos, size)
    open_closure = 1.0 - opening(size, yaw) / (2 * FINGER_TRAVEL)
    sim.set_gripper(open_closure)
    yield from move_ee(sim, (pos[0], pos[1], pos[2] + size[2] / 2 + APPROACH_DZ), yaw)
    yield from move_ee(sim, (pos[0], pos[1], z_grasp), yaw, speed=0.15)
    yield from gripper(sim, 1.0, 0.6)
    if min(sim.finger_contacts(oid)) < TOUCH_N:
        raise ProcedureFailed("the object is not between both fingers after closing")
    grasp_point = sim.ee_pose()[0]
    yield from move_ee(sim, grasp_point + (0, 0, LIFT_DZ), yaw, speed=0.15)
    force = 0.0
    lift = 0.0
    for _ in range(steps(HOLD_S)):
        yield
        lift = sim.object_position(oid)[2] - rest[2]
        forces = sim.finger_contacts(oid)
        if lift < LIFTED_MIN:
            raise ProcedureFailed(f"the object is only {lift * 100:.1f} cm off the table")
        if min(forces) < TOUCH_N:
            raise ProcedureFailed("the object slipped out from between the fingers")
        force = sum(forces)
    return Grasp(oid, yaw, rest, open_closure, lift_m=float(lift), force_n=float(force))


def put_down(sim: ArmSim, grasp: Grasp, spot, size) -> Motion:
    """Lower the held object until its bottom is just above the table at ``spot`` (x, y), release,
    and rise clear. Returns the object's resting centre."""
    oid = grasp.object_id
    offset = sim.object_position(oid) - sim.ee_pose()[0]  # the object may have settled in the grasp
    z_centre = sim.world.table_top + size[2] / 2 + PLACE_CLEARANCE
    ee_goal = np.array([spot[0], spot[1], z_centre]) - offset
    yield from move_ee(sim, ee_goal + (0, 0, APPROACH_DZ), grasp.yaw)
    yield from move_ee(sim, ee_goal, grasp.yaw, speed=0.1)
    yield from gripper(sim, grasp.release_closure, 0.5)
    yield from move_ee(sim, ee_goal + (0, 0, APPROACH_DZ), grasp.yaw)
    yield from wait(0.2)
    if max(sim.finger_contacts(oid)) > TOUCH_N:
        raise ProcedureFailed("the object is still stuck to the fingers after release")
    return sim.object_position(oid)
