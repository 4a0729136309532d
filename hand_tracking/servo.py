"""Seed 004's pure core: 21 hand landmarks -> five descriptors -> six servo angles, stabilised.

Descriptors (seed 004 §2.4.2), from MediaPipe's 21 landmarks (x, y normalised to
the image, y down; z relative depth):

- palm position: the mean of the wrist (0) and the four MCPs (5, 9, 13, 17), x and y;
- apparent hand size: wrist (0) to middle MCP (9) in the image plane (the depth cue);
- wrist rotation: the angle of the index MCP (5) -> pinky MCP (17) axis in the image, degrees;
- hand pitch: the angle of wrist (0) -> middle MCP (9) out of the image plane, degrees;
- pinch distance: thumb tip (4) to index tip (8), over the hand size (so it does not
  change with distance to the camera).

Mapping (§2.4.3), against the reference pose stored at calibration, each servo 90° at
the reference: horizontal palm displacement -> servo 0 (base rotation), vertical ->
servo 1 (arm tilt), hand size -> servo 2 (extension), wrist rotation -> servo 3,
hand pitch -> servo 4, pinch -> servo 5 (gripper). Every servo is clamped to
[0, 180]°, the gripper further to [0, 140]°.

Stabilisation (§2.4.4): per servo the mean of the last 3 targets; at most one
command per 0.03 s (frame timestamps, not the wall clock); a servo moves only when
its filtered angle is at least 2° from the value last applied. Pinch toggles the
gripper: each time the pinch distance falls below ``pinch_close`` (and it must rise
above ``pinch_open`` before the next toggle); ``pinch_mode: hold`` is §2.4.4's
reading instead (closed while pinched). Gradual return home (§2.4.5): when the
hand is lost for ``lost_s`` (or on ``reset``) the servos step back to home by
``home_step_deg`` per command interval.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

N_LANDMARKS = 21
WRIST, THUMB_TIP, INDEX_MCP, INDEX_TIP, MIDDLE_MCP, RING_MCP, PINKY_MCP = 0, 4, 5, 8, 9, 13, 17
PALM = (WRIST, INDEX_MCP, MIDDLE_MCP, RING_MCP, PINKY_MCP)
N_SERVOS = 6
GRIPPER = 5
HOME_DEG = (90.0, 90.0, 90.0, 90.0, 90.0, 0.0)  # servo 5: the gripper open


@dataclass(frozen=True)
class Descriptors:
    palm_x: float
    palm_y: float
    size: float
    rotation_deg: float
    pitch_deg: float
    pinch: float


def descriptors(lm: np.ndarray) -> Descriptors:
    """Seed 004 §2.4.2's five descriptors of one hand, landmarks as a (21, 3) array."""
    lm = np.asarray(lm, float)
    if lm.shape != (N_LANDMARKS, 3) or not np.all(np.isfinite(lm)):
        raise ValueError(f"expected 21 finite landmarks (x, y, z), got shape {lm.shape}")
    palm = lm[list(PALM), :2].mean(axis=0)
    size = float(np.linalg.norm(lm[MIDDLE_MCP, :2] - lm[WRIST, :2]))
    if size <= 1e-6:
        raise ValueError("degenerate hand: wrist and middle MCP coincide")
    across = lm[PINKY_MCP, :2] - lm[INDEX_MCP, :2]
    rotation = float(np.degrees(np.arctan2(across[1], across[0])))
    up = lm[MIDDLE_MCP] - lm[WRIST]  # y grows downward: an upright hand has up[1] < 0
    pitch = float(np.degrees(np.arctan2(-up[2], -up[1])))
    pinch = float(np.linalg.norm(lm[THUMB_TIP] - lm[INDEX_TIP])) / size
    return Descriptors(float(palm[0]), float(palm[1]), size, rotation, pitch, pinch)


@dataclass(frozen=True)
class ServoConfig:
    base_deg_per_width: float = 150.0    # servo 0 per image width of palm travel
    tilt_deg_per_height: float = 120.0   # servo 1 per image height
    extension_deg: float = 90.0          # servo 2 per 100 % change of hand size
    rotation_gain: float = 1.0           # servo 3 per degree of wrist rotation
    pitch_gain: float = 1.0              # servo 4 per degree of hand pitch
    average_samples: int = 3             # seed 004 §2.4.4
    min_interval_s: float = 0.03
    threshold_deg: float = 2.0
    servo_max_deg: float = 180.0
    gripper_max_deg: float = 140.0       # the embedded controller's clamp on the gripper
    gripper_closed_deg: float = 140.0
    pinch_close: float = 0.35            # pinch distance / hand size below which the fingers touch
    pinch_open: float = 0.5              # ... and above which they have parted again
    pinch_mode: str = "toggle"           # toggle | hold
    lost_s: float = 0.5                  # no hand this long: go home
    home_step_deg: float = 2.0           # per command interval on the way home


@dataclass(frozen=True)
class Reference:
    palm_x: float
    palm_y: float
    size: float
    rotation_deg: float
    pitch_deg: float


class ServoMapper:
    """``step(t_s, landmarks or None) -> six servo angles (degrees) or None`` (nothing to send)."""

    def __init__(self, cfg: ServoConfig = ServoConfig()):
        if cfg.pinch_mode not in ("toggle", "hold"):
            raise ValueError(f"pinch_mode {cfg.pinch_mode!r}: expected toggle or hold")
        self.cfg = cfg
        self.ref: Reference | None = None
        self.buffers = [deque(maxlen=cfg.average_samples) for _ in range(GRIPPER)]
        self.applied = np.array(HOME_DEG)
        self.last_sent_s: float | None = None
        self.last_seen_s: float | None = None
        self.closed = False
        self.pinched = False
        self.homing = False
        self.sent = 0

    def calibrate(self, d: Descriptors) -> None:
        """Store this pose as the reference (seed 004 §2.4.3); the arm is sent home."""
        self.ref = Reference(d.palm_x, d.palm_y, d.size, d.rotation_deg, d.pitch_deg)
        for b in self.buffers:
            b.clear()
        self.applied = np.array(HOME_DEG)
        self.homing = False

    def reset(self) -> None:
        """The GUI's reset: step back home gradually."""
        self.homing = True
        for b in self.buffers:
            b.clear()

    def targets(self, d: Descriptors) -> np.ndarray:
        """The five arm servo targets before filtering, clamped."""
        c, r = self.cfg, self.ref
        raw = np.array([
            90.0 + c.base_deg_per_width * (d.palm_x - r.palm_x),
            90.0 + c.tilt_deg_per_height * (r.palm_y - d.palm_y),      # image y grows downward
            90.0 + c.extension_deg * (d.size / r.size - 1.0),
            90.0 + c.rotation_gain * _wrap(d.rotation_deg - r.rotation_deg),
            90.0 + c.pitch_gain * _wrap(d.pitch_deg - r.pitch_deg),
        ])
        return np.clip(raw, 0.0, c.servo_max_deg)

    def _gripper(self, pinch: float) -> bool:
        """True when the gripper state changed."""
        c = self.cfg
        was = self.closed
        if pinch < c.pinch_close and not self.pinched:
            self.pinched = True
            self.closed = (not self.closed) if c.pinch_mode == "toggle" else True
        elif pinch > c.pinch_open and self.pinched:
            self.pinched = False
            if c.pinch_mode == "hold":
                self.closed = False
        return self.closed != was

    def step(self, t_s: float, landmarks: np.ndarray | None) -> np.ndarray | None:
        c = self.cfg
        toggled = False
        if landmarks is not None:
            d = descriptors(landmarks)
            if self.ref is None:
                self.calibrate(d)  # the first pose seen is the reference until calibrate() again
            self.last_seen_s = t_s
            self.homing = False
            toggled = self._gripper(d.pinch)
            for b, v in zip(self.buffers, self.targets(d)):
                b.append(v)
        elif self.last_seen_s is not None and t_s - self.last_seen_s >= c.lost_s:
            self.homing = True
        if self.last_sent_s is not None and t_s - self.last_sent_s < c.min_interval_s - 1e-9:
            return None  # rate limit; a toggle waits for the next allowed command
        new = self.applied.copy()
        if self.homing:
            home = np.array(HOME_DEG)
            new = self.applied + np.clip(home - self.applied, -c.home_step_deg, c.home_step_deg)
            self.closed = False
        elif landmarks is not None:
            filtered = np.array([np.mean(b) for b in self.buffers])
            moved = np.abs(filtered - self.applied[:GRIPPER]) >= c.threshold_deg
            new[:GRIPPER] = np.where(moved, filtered, self.applied[:GRIPPER])
        new[GRIPPER] = min(c.gripper_closed_deg if self.closed else HOME_DEG[GRIPPER], c.gripper_max_deg)
        if np.array_equal(new, self.applied) and not toggled:
            return None
        self.applied = new
        self.last_sent_s = t_s
        self.sent += 1
        return new.copy()


def _wrap(deg: float) -> float:
    return (deg + 180.0) % 360.0 - 180.0
