"""Held-out accuracy on the simulated sleeve: calibrate (6 s per gesture, seed 000), then a later pass.

The held-out pass holds every gesture once more, in another order and with
other force ramps, after the calibration (so fatigue, electrode slip and
amplitude wander have moved on). Accuracy is per window.
"""

from __future__ import annotations

import numpy as np

from .evaluation import score
from .filters import filter_offline
from .settings import Settings
from .sources.script import ScriptSegment
from .sources.sim import Nuisances, SimSleeve
from .training import train

# the subset a robot task needs (seed 000: "four to six gestures"): rest, fist, open_hand, point,
# wrist_extension, wrist_flexion of biosleeve16
SIX = (0, 1, 2, 6, 9, 14)
Z = (0.0, 0.0, 0.0)


def held_out_accuracy(gestures: tuple[int, ...], s: Settings, seconds: float = 6.0, seed: int = 0,
                      nuisances: Nuisances = Nuisances(), fs: float = 1000.0, n_channels: int = 16,
                      anatomy: bool = False) -> float:
    sim = SimSleeve(16, fs, n_channels, nuisances=nuisances, seed=seed, anatomy=anatomy)
    rng = np.random.default_rng(seed + 1)
    cal = [ScriptSegment(g, seconds, (0.3, 1.0), Z, Z) for g in gestures]
    test = [ScriptSegment(int(g), seconds, tuple(rng.uniform(0.3, 1.0, 2)), Z, Z) for g in rng.permutation(gestures)]
    sim.play(cal + test)
    parts = []
    for seg in cal + test:
        x, _labels, _imu = sim.read(int(round(seg.duration_s * fs)))
        parts.append((filter_offline(x, fs, s.filter), seg.gesture))
    model = train(parts[:len(cal)], fs, n_channels, tuple(f"g{i}" for i in range(16)), s)
    correct, total = score(model, parts[len(cal):])
    return correct / total
