"""Seed 001 §IV grasp: MAV2 onset detection and a fuzzy controller with a last-state latch.

A flexor (FDS) and an extensor (EDC) channel of the sleeve's EMG are cut into
windows. The flexor's MAV2 (eq. 22) above ``onset`` launches the fuzzy
controller; the extensor's MAV2 above ``release`` opens the gripper and
returns to rest. While launched, the normalised RMS (eqs. 23, 24) of both
channels and the last gripper position go through triangular memberships, a
generated rule base of 5 x 5 x 7 = 175 rules (seed 001's count), max-min
inference and centre-of-area defuzzification (eq. 25). The last-state input
is what latches the grasp while the EMG relaxes in the hold phase.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from protocol.emg_levels import mav2, window_samples

from .config import GraspConfig

N_IN = 5    # very low, low, medium, high, very high
N_OUT = 7   # opened, very wide, wide, very low / low / medium / high grasping
UNIVERSE = np.linspace(-1.0 / 6.0, 7.0 / 6.0, 281)  # output axis; end sets are whole triangles


def rms(x: np.ndarray) -> float:
    """Seed 001 eq. 23."""
    return float(np.sqrt(np.mean(np.square(x))))


def normalise(y: float, y_min: float, y_max: float, lo: float = 0.0, hi: float = 10.0) -> float:
    """Seed 001 eq. 24 onto [lo, hi] (the paper's 0..10), clipped to that range."""
    yn = (hi - lo) * (y - y_min) / (y_max - y_min) + lo
    return float(np.clip(yn, lo, hi))


def triangles(x: float | np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Memberships of x in evenly spaced triangles peaking at ``centres`` (shape (..., n))."""
    width = centres[1] - centres[0]
    x = np.asarray(x, float)[..., None]
    return np.clip(1.0 - np.abs(x - centres) / width, 0.0, 1.0)


IN_CENTRES = np.linspace(0.0, 10.0, N_IN)
OUT_CENTRES = np.linspace(0.0, 1.0, N_OUT)
OUT_SETS = triangles(UNIVERSE, OUT_CENTRES)  # (len(UNIVERSE), 7)


def rule_output(f: int, e: int, last: int) -> int:
    """Consequent of the rule (flexor level f, extensor level e, last-state level last).

    Extensor dominating: open. Flexor dominating: grasp at least as hard as the
    flexor level says (very low grasping .. high grasping) and never looser
    than the last state. Otherwise (relaxed, the hold phase): the last state.
    """
    if e >= 2 and e > f:
        return 0
    if f >= 1 and f > e:
        return max(last, f + 2)
    return last


RULES = np.array([[[rule_output(f, e, s) for s in range(N_OUT)] for e in range(N_IN)] for f in range(N_IN)])


def fuzzy_position(flexor: float, extensor: float, last: float) -> float:
    """Gripper position 0 (open) .. 1 (closed) from normalised RMS (0..10) and the last position."""
    mf = triangles(np.clip(flexor, 0.0, 10.0), IN_CENTRES)
    me = triangles(np.clip(extensor, 0.0, 10.0), IN_CENTRES)
    ml = triangles(np.clip(last, 0.0, 1.0), OUT_CENTRES)
    strength = np.minimum(np.minimum(mf[:, None, None], me[None, :, None]), ml[None, None, :])
    fired = np.zeros(N_OUT)
    np.maximum.at(fired, RULES.ravel(), strength.ravel())  # max over rules with the same consequent
    agg = np.max(np.minimum(OUT_SETS, fired[None, :]), axis=1)
    area = agg.sum()
    if area <= 0.0:
        return float(np.clip(last, 0.0, 1.0))
    return float(np.clip((agg * UNIVERSE).sum() / area, 0.0, 1.0))  # eq. 25, centre of area


def grasp_channels(emg_levels: dict[str, list[float]], rest: str, flexion: str, extension: str) -> dict:
    """The user's flexor and extensor channels and their Ymin / Ymax (seed 001 eq. 24), from a
    sleeve calibration's ``emg_levels`` (gesture -> each channel's median MAV2, protocol.emg_levels).

    The flexor channel is the one whose MAV2 rises most in the flexion (a fist) over the
    extension, the extensor the reverse, so the channel picked is the one that tells the
    two apart, not one that sees both through crosstalk. Ymin is the channel's level at
    rest, Ymax its level in its own contraction. Returns the grasp's ``flexor`` and
    ``extensor`` sections; a ValueError says which recording is missing or why none fits."""
    missing = [g for g in (rest, flexion, extension) if g not in emg_levels]
    if missing:
        raise ValueError(f"grasp calibration: the sleeve's calibration has no {', '.join(missing)} recording")
    try:
        m_rest, m_flex, m_ext = (np.asarray(emg_levels[g], float) for g in (rest, flexion, extension))
    except (TypeError, ValueError):
        raise ValueError("grasp calibration: emg_levels must be lists of numbers") from None
    if not m_rest.shape == m_flex.shape == m_ext.shape or m_rest.ndim != 1 or not len(m_rest):
        raise ValueError("grasp calibration: the gestures' levels are not one number per channel, alike")
    if not all(np.isfinite(m).all() for m in (m_rest, m_flex, m_ext)):
        raise ValueError("grasp calibration: a level is not finite")
    flexor = int(np.argmax(m_flex - m_ext))
    extensor = int(np.argmax(m_ext - m_flex))
    if m_flex[flexor] <= m_rest[flexor] or m_ext[extensor] <= m_rest[extensor]:
        raise ValueError(f"grasp calibration: no channel rises above rest in the {flexion} or the {extension}")
    return {"flexor": {"channel": flexor, "min": float(m_rest[flexor]), "max": float(m_flex[flexor])},
            "extensor": {"channel": extensor, "min": float(m_rest[extensor]), "max": float(m_ext[extensor])}}


class GraspController:
    """Windows the two EMG channels and runs onset, fuzzy grasp and release."""

    def __init__(self, cfg: GraspConfig):
        self.cfg = cfg
        self.window: deque[tuple[float, float]] = deque()
        self.n_window = 0
        self.n_step = 0
        self.since_step = 0
        self.launched = False
        self.position = 0.0  # the last state; the gripper starts open (seed 001 §IV-C)

    def reset(self) -> None:
        self.window.clear()
        self.since_step = 0
        self.launched = False
        self.position = 0.0

    def feed(self, samples: np.ndarray, fs: float, t0_ns: int) -> list[tuple[int, float]]:
        """EMG samples (n, channels) -> [(window end t_ns, gripper position)] for each completed step."""
        c = self.cfg
        need = max(c.flexor.channel, c.extensor.channel) + 1
        if samples.ndim != 2 or samples.shape[1] < need:
            raise ValueError(f"emg block has {samples.shape[-1]} channels; the grasp reads channel {need - 1}")
        self.n_window = window_samples(fs, c.window_ms)
        self.n_step = max(1, int(round(c.step_ms * fs / 1000.0)))
        out = []
        for i, row in enumerate(samples):
            self.window.append((float(row[c.flexor.channel]), float(row[c.extensor.channel])))
            while len(self.window) > self.n_window:
                self.window.popleft()
            self.since_step += 1
            if len(self.window) == self.n_window and self.since_step >= self.n_step:
                self.since_step = 0
                out.append((t0_ns + int(round(i * 1e9 / fs)), self.update()))
        return out

    def update(self) -> float:
        w = np.asarray(self.window)
        flex, ext = w[:, 0] - w[:, 0].mean(), w[:, 1] - w[:, 1].mean()  # offsets carry no force
        c = self.cfg
        flex_mav2 = normalise(mav2(flex), c.flexor.min, c.flexor.max)
        ext_mav2 = normalise(mav2(ext), c.extensor.min, c.extensor.max)
        if self.launched and ext_mav2 > c.release:
            self.launched, self.position = False, 0.0  # release: open and back to rest
        elif not self.launched and flex_mav2 > c.onset:
            self.launched = True
        if self.launched:
            self.position = fuzzy_position(normalise(rms(flex), c.flexor.min, c.flexor.max),
                                           normalise(rms(ext), c.extensor.min, c.extensor.max),
                                           self.position)
        return self.position
