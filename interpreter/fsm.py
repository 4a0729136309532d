"""Seed 002 §2.3 finite-state-machine teleoperation with the hybrid reference frame (§2.2).

States Idle / Translate / Rotate / FineTune; a motion mode (translation,
rotation) and a control mode (coarse, fine) chosen in Idle. Gestures play
roles G1..G12 (which gesture plays which role is the command set's choice):
G1-G6 translate along +-x, +-y, +-z of the camera frame {C}; G1/G2, G3/G4,
G7/G8 rotate about x (yaw), y (pitch), z (roll); G9 pause (back to Idle),
G10 translation <-> rotation, G11 coarse <-> fine, G12 gripper open / close.
There is no direct transition between Translate, Rotate and FineTune.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import FsmConfig
from .geometry import matrix_rotvec, rotvec_matrix

IDLE, TRANSLATE, ROTATE, FINETUNE = "Idle", "Translate", "Rotate", "FineTune"
TRANSLATION, ROTATION = "translation", "rotation"
COARSE, FINE = "coarse", "fine"

# role -> (axis, sign) in the motion mode's frame
TRANSLATION_AXES = {"G1": (0, 1), "G2": (0, -1), "G3": (1, 1), "G4": (1, -1), "G5": (2, 1), "G6": (2, -1)}
ROTATION_AXES = {"G1": (0, 1), "G2": (0, -1), "G3": (1, 1), "G4": (1, -1), "G7": (2, 1), "G8": (2, -1)}


@dataclass(frozen=True)
class Mode:
    state: str = IDLE
    motion: str = TRANSLATION   # seed 002: Idle defaults to translation ...
    control: str = FINE         # ... and fine adjustment

    def label(self) -> str:
        return f"{self.state}/{self.control}-{self.motion}"


def motion_axes(motion: str) -> dict:
    return TRANSLATION_AXES if motion == TRANSLATION else ROTATION_AXES


def transition(mode: Mode, role: str) -> Mode:
    """The full transition table of seed 002 §2.3.2 for one gesture onset."""
    if mode.state == IDLE:
        if role == "G10":
            return Mode(IDLE, ROTATION if mode.motion == TRANSLATION else TRANSLATION, mode.control)
        if role == "G11":
            return Mode(IDLE, mode.motion, FINE if mode.control == COARSE else COARSE)
        if role in motion_axes(mode.motion):
            if mode.control == FINE:
                return Mode(FINETUNE, mode.motion, mode.control)
            return Mode(TRANSLATE if mode.motion == TRANSLATION else ROTATE, mode.motion, mode.control)
        return mode  # G9 stays in Idle; G12 and roles of the other motion mode change no state
    if role == "G9":
        return Mode(IDLE, mode.motion, mode.control)  # Idle keeps the mode it came from
    return mode  # self-loops; G10 / G11 are only honoured in Idle


class FsmTeleop:
    """The FSM plus the progressive step counts; produces base-frame increments."""

    def __init__(self, cfg: FsmConfig):
        self.cfg = cfg
        self.R_CB = cfg.R_BC.T  # {C} -> {B}
        self.mode = Mode()
        self.steps = np.zeros(3, int)  # progressive coarse counts per axis, in {C} or {T}
        self.gripper_closed = False

    def reset(self) -> None:
        self.mode = Mode()
        self.steps[:] = 0

    def onset(self, role: str) -> bool:
        """A debounced gesture onset. Returns True when the mode changed."""
        before = self.mode
        self.mode = transition(before, role)
        if self.mode.state == IDLE and before.state != IDLE:
            self.steps[:] = 0  # pause stops the sustained motion
        coarse = self.mode.state in (TRANSLATE, ROTATE)
        axes = motion_axes(self.mode.motion)
        if coarse and role in axes:
            # seed 002: a repeated gesture adds a step, the reverse gesture removes one
            axis, sign = axes[role]
            self.steps[axis] = int(np.clip(self.steps[axis] + sign, -self.cfg.max_steps, self.cfg.max_steps))
        if role == "G12":
            self.gripper_closed = not self.gripper_closed
        return self.mode != before

    def increment(self, held_role: str | None, dt_s: float, R_TB: np.ndarray) -> tuple | None:
        """(dp_B, drot_B) for the interval dt_s, or None when nothing moves.

        The step sizes are per tick at rate_hz (seed 002 §3.1), so an interval
        of dt_s carries dt_s * rate_hz ticks.
        """
        ticks = dt_s * self.cfg.rate_hz
        if self.mode.state in (TRANSLATE, ROTATE):
            counts = self.steps.astype(float)
        elif self.mode.state == FINETUNE and held_role in motion_axes(self.mode.motion):
            axis, sign = motion_axes(self.mode.motion)[held_role]
            counts = np.zeros(3)
            counts[axis] = sign  # fine: one fixed step on one degree of freedom while held
        else:
            return None
        if not counts.any():
            return None
        if self.mode.motion == TRANSLATION:
            return self.translation_base(counts * self.cfg.dp0_m * ticks), np.zeros(3)
        return np.zeros(3), self.rotation_base(counts * self.cfg.theta0_rad * ticks, R_TB)

    def translation_base(self, dp_C: np.ndarray) -> np.ndarray:
        """Seed 002 Translate: q_B <- q_B + R_CB dp_C."""
        return self.R_CB @ dp_C

    def rotation_base(self, rotvec: np.ndarray, R_TB: np.ndarray) -> np.ndarray:
        """The base-frame rotation vector w with R_TB' = exp(w) R_TB.

        Gripper, {C}: R_TB' = R_CB dR_C R_BC R_TB, so exp(w) = R_CB dR_C R_BC.
        Dexterous hand, {T}: R_TB' = R_TB dR_T, so exp(w) = R_TB dR_T R_TB^T.
        """
        dR = rotvec_matrix(rotvec)
        if self.cfg.end_effector == "gripper":
            return matrix_rotvec(self.R_CB @ dR @ self.cfg.R_BC)
        return matrix_rotvec(R_TB @ dR @ R_TB.T)
