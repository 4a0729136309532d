"""Seed 002 §2.3 finite-state-machine teleoperation with the hybrid reference frame (§2.2).

States Idle / Translate / Rotate / FineTune; a motion mode (translation,
rotation) and a control mode (coarse, fine) chosen in Idle. Gestures play
roles G1..G12 (which gesture plays which role is the command set's choice):
G1-G6 translate along +-x, +-y, +-z of the camera frame {C}; G1/G2, G3/G4,
G7/G8 rotate about x (yaw), y (pitch), z (roll); G9 pause (back to Idle),
G10 translation <-> rotation, G11 coarse <-> fine, G12 gripper open / close.
There is no direct transition between Translate, Rotate and FineTune.

Seed 002 §3.3's five comparison methods (``FsmConfig.method``; a command set
chooses one):

- Hybrid_All: the FSM above; translation in {C}, rotation in {C} for a gripper
  and in the tool frame {T} for a dexterous hand (the hybrid reference frame).
- Hybrid_Discrete: the same frames without the FSM: G1-G6 translate and G1-G4,
  G7, G8 rotate only while held, one degree of freedom at the fixed base step;
  G10 switches translation <-> rotation (G12 still works the gripper).
- Camera / Base / Tool: Hybrid_Discrete's logic with both translation and
  rotation in {C} / {B} / {T}.

Each motion step also gives seed 002's misalignment metric M (eqs. 1-2): the
angle between the motion the operator expects (translation along the
gesture's screen axis; rotation about the screen axis for a gripper, about the
tool's own axis for a dexterous hand, §2.2.2) and the motion the chosen frame
produces. The hybrid frame makes it 0 by construction; {B} and {T} generally do not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol import fsm_state
from protocol.fsm_state import COARSE, DISCRETE, FINE, FINETUNE, IDLE, ROTATE, ROTATION, TRANSLATE, TRANSLATION

from .config import FSM_METHODS, FsmConfig
from .geometry import matrix_rotvec, rotvec_matrix

HYBRID_ALL = "Hybrid_All"  # the one method with the FSM (FSM_METHODS: all of them and their frames)
CAMERA_FRAME, BASE_FRAME, TOOL_FRAME, HYBRID_FRAME = "C", "B", "T", "hybrid"

# role -> (axis, sign) in the motion mode's frame
TRANSLATION_AXES = {"G1": (0, 1), "G2": (0, -1), "G3": (1, 1), "G4": (1, -1), "G5": (2, 1), "G6": (2, -1)}
ROTATION_AXES = {"G1": (0, 1), "G2": (0, -1), "G3": (1, 1), "G4": (1, -1), "G7": (2, 1), "G8": (2, -1)}


@dataclass(frozen=True)
class Mode:
    state: str = IDLE
    motion: str = TRANSLATION   # seed 002: Idle defaults to translation ...
    control: str = FINE         # ... and fine adjustment

    def label(self) -> str:
        """What seed 002 §2.3.3's screen shows of it (protocol/fsm_state.py)."""
        return fsm_state.label(fsm_state.FsmState(self.state, self.motion, self.control))


def motion_axes(motion: str) -> dict:
    return TRANSLATION_AXES if motion == TRANSLATION else ROTATION_AXES


def discrete_transition(mode: Mode, role: str) -> Mode:
    """Seed 002 §3.3 Hybrid_Discrete (and Camera, Base, Tool): G10 switches the motion mode, nothing else."""
    if role == "G10":
        return Mode(DISCRETE, ROTATION if mode.motion == TRANSLATION else TRANSLATION, FINE)
    return mode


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
    """The FSM (or a discrete comparison method) plus the progressive step counts;
    produces base-frame increments and the misalignment M of each."""

    def __init__(self, cfg: FsmConfig):
        self.cfg = cfg
        self.R_CB = cfg.R_BC.T  # {C} -> {B}
        self.fsm = cfg.method == HYBRID_ALL
        self.frames = {TRANSLATION: FSM_METHODS[cfg.method][0], ROTATION: self._rotation_frame(cfg)}
        # the frame the operator expects each motion in (seed 002 §2.2.2): the screen for
        # translation; for rotation the screen (gripper) or the tool itself (dexterous hand)
        self.expected = {TRANSLATION: CAMERA_FRAME,
                         ROTATION: CAMERA_FRAME if cfg.end_effector == "gripper" else TOOL_FRAME}
        self.mode = self._initial()
        self.steps = np.zeros(3, int)  # progressive coarse counts per axis, in the motion's frame
        self.gripper_closed = False
        self.misalignment_deg: dict[str, float | None] = {TRANSLATION: None, ROTATION: None}
        self._m_sum = {TRANSLATION: 0.0, ROTATION: 0.0}
        self._m_n = {TRANSLATION: 0, ROTATION: 0}

    @staticmethod
    def _rotation_frame(cfg: FsmConfig) -> str:
        frame = FSM_METHODS[cfg.method][1]
        if frame == HYBRID_FRAME:  # seed 002 §2.2.3: bind a gripper to {C}, a dexterous hand to {T}
            return CAMERA_FRAME if cfg.end_effector == "gripper" else TOOL_FRAME
        return frame

    def _initial(self) -> Mode:
        return Mode() if self.fsm else Mode(DISCRETE, TRANSLATION, FINE)

    def reset(self) -> None:
        self.mode = self._initial()
        self.steps[:] = 0

    def onset(self, role: str) -> bool:
        """A debounced gesture onset. Returns True when the mode changed."""
        before = self.mode
        self.mode = (transition if self.fsm else discrete_transition)(before, role)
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
        elif self.mode.state in (FINETUNE, DISCRETE) and held_role in motion_axes(self.mode.motion):
            axis, sign = motion_axes(self.mode.motion)[held_role]
            counts = np.zeros(3)
            counts[axis] = sign  # fine: one fixed step on one degree of freedom while held
        else:
            return None
        if not counts.any():
            return None
        motion = self.mode.motion
        self._misalign(motion, counts, R_TB)
        if motion == TRANSLATION:
            return self.translation_base(counts * self.cfg.dp0_m * ticks, R_TB), np.zeros(3)
        return np.zeros(3), self.rotation_base(counts * self.cfg.theta0_rad * ticks, R_TB)

    def to_base(self, frame: str, R_TB: np.ndarray) -> np.ndarray:
        """The rotation taking a vector in ``frame`` ({C}, {B} or {T}) to the base frame {B}."""
        return {CAMERA_FRAME: self.R_CB, BASE_FRAME: np.eye(3), TOOL_FRAME: R_TB}[frame]

    def translation_base(self, dp: np.ndarray, R_TB: np.ndarray | None = None) -> np.ndarray:
        """dp_B = R_FB dp_F for the method's translation frame F (Hybrid: Translate's q_B <- q_B + R_CB dp_C)."""
        return self.to_base(self.frames[TRANSLATION], np.eye(3) if R_TB is None else R_TB) @ dp

    def rotation_base(self, rotvec: np.ndarray, R_TB: np.ndarray) -> np.ndarray:
        """The base-frame rotation vector w with R_TB' = exp(w) R_TB.

        {C} (gripper): R_TB' = R_CB dR_C R_BC R_TB, so exp(w) = R_CB dR_C R_BC.
        {T} (dexterous hand): R_TB' = R_TB dR_T, so exp(w) = R_TB dR_T R_TB^T.
        {B}: R_TB' = dR_B R_TB. In each case w = R_FB rotvec, computed from the matrices.
        """
        R_FB = self.to_base(self.frames[ROTATION], R_TB)
        return matrix_rotvec(R_FB @ rotvec_matrix(rotvec) @ R_FB.T)

    def _misalign(self, motion: str, counts: np.ndarray, R_TB: np.ndarray) -> None:
        """Seed 002 eqs. 1-2: M = acos(v_exp . v_act / |v_exp| |v_act|), both seen from {C}."""
        actual = self.cfg.R_BC @ self.to_base(self.frames[motion], R_TB) @ counts
        expected = self.cfg.R_BC @ self.to_base(self.expected[motion], R_TB) @ counts
        m = misalignment_deg(expected, actual)
        self.misalignment_deg[motion] = m
        self._m_sum[motion] += m
        self._m_n[motion] += 1

    def report(self) -> dict:
        """The method, its frames and M (last and mean over motion steps) for status."""
        mean = {k: (round(self._m_sum[k] / n, 3) if (n := self._m_n[k]) else None) for k in self._m_sum}
        last = {k: (None if v is None else round(v, 3)) for k, v in self.misalignment_deg.items()}
        return {"method": self.cfg.method, "end_effector": self.cfg.end_effector,
                "translation_frame": self.frames[TRANSLATION], "rotation_frame": self.frames[ROTATION],
                "misalignment_deg": last, "misalignment_mean_deg": mean, "steps": self._m_n.copy()}


def misalignment_deg(expected: np.ndarray, actual: np.ndarray) -> float:
    """Seed 002 eq. 1 (translation directions) and eq. 2 (rotation axes), in degrees."""
    c = float(expected @ actual) / (np.linalg.norm(expected) * np.linalg.norm(actual))
    return math.degrees(math.acos(min(1.0, max(-1.0, c))))
