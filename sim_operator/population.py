"""Operator parameters as a population (seed 002 §4.2: novices and experienced users).

Every trial draws one operator from a seeded generator, so a trial repeats exactly.
Ranges are a person's: simple visual reaction time about 0.2-0.3 s, slower for novices;
a deliberate gesture held 0.4-0.8 s; the arm kept still a moment after forming or letting go of
a mimicry gesture, as a user learns to (the sleeve decides on a 240 ms window and confirms an
onset over several, so a gesture is read a little after it starts and after it ends); perception of a position on a screen to a few
millimetres laterally and worse in depth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class OperatorParams:
    level: str
    reaction_s: float          # from seeing a change to starting the next gesture
    hold_s: float              # how long a discrete gesture is held
    transition_s: float        # rest between two gestures (releasing one, forming the next)
    perception_delay_s: float  # the screen's latency plus the eye's
    lateral_noise_m: float     # sd of a perceived position across the camera's line of sight
    depth_noise_m: float       # sd along it (depth from a 2-D image is worse)
    pointing_noise_deg: float  # sd of the forearm's aim when pointing
    servo_gain: float          # fraction of the seen error a hand motion removes per reaction
    tolerance_m: float         # an error the operator accepts as done
    settle_s: float            # arm kept still after forming or letting go of a mimicry gesture


# (low, high) of a uniform draw per parameter and level; a new parameter goes last, so the
# others' draws (and earlier trials) stay as they were
LEVELS: dict[str, dict[str, tuple[float, float]]] = {
    "novice": {"reaction_s": (0.30, 0.45), "hold_s": (0.55, 0.8), "transition_s": (0.25, 0.4),
               "perception_delay_s": (0.10, 0.15), "lateral_noise_m": (0.002, 0.004),
               "depth_noise_m": (0.005, 0.009), "pointing_noise_deg": (1.5, 3.0),
               "servo_gain": (0.35, 0.5), "tolerance_m": (0.008, 0.012),
               "settle_s": (0.35, 0.6)},
    "experienced": {"reaction_s": (0.20, 0.28), "hold_s": (0.4, 0.55), "transition_s": (0.15, 0.25),
                    "perception_delay_s": (0.08, 0.12), "lateral_noise_m": (0.001, 0.003),
                    "depth_noise_m": (0.003, 0.006), "pointing_noise_deg": (0.8, 1.8),
                    "servo_gain": (0.5, 0.7), "tolerance_m": (0.006, 0.01),
                    "settle_s": (0.3, 0.45)},
}
NOVICE_SHARE = 0.5


def draw(rng: np.random.Generator, level: str | None = None) -> OperatorParams:
    """One operator; ``level`` None draws it too (half novices, half experienced)."""
    if level is None:
        level = "novice" if rng.random() < NOVICE_SHARE else "experienced"
    if level not in LEVELS:
        raise ValueError(f"operator level {level!r}: expected one of {', '.join(LEVELS)}")
    return OperatorParams(level, **{k: float(rng.uniform(*r)) for k, r in LEVELS[level].items()})
