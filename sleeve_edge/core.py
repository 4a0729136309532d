"""The pure core of the sleeve: EMG blocks and IMU samples in, one GestureDecision per window out.

step(message) uses only the messages' own timestamps: a window's decision
carries t_ns = the time of its last sample, computed from the block's first
sample time and fs. Replaying a recording into it gives the same decisions.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from protocol.messages import EmgBlock, GestureDecision, ImuSample, Message

from .features import extract
from .filters import StreamingFilter, settle_samples
from .force import rho
from .model_store import EdgeModel
from .pitch import PitchBins
from .postprocess import MajorityVote, reject
from .windows import Windower, to_samples


def rest_index(class_names: tuple[str, ...], rest: str = "rest") -> int:
    """The rest class among the names: ``rest`` when it is one of them, else the first."""
    return class_names.index(rest) if rest in class_names else 0


class EdgeCore:
    def __init__(self, model: EdgeModel, pitch_bins: int = 0, rest: str = "rest", pitch_edges: tuple = ()):
        self.model = model
        s = model.settings
        self.filter = StreamingFilter(model.fs, model.n_channels, s.filter)
        self.settle = settle_samples(model.fs)
        self.windower = Windower(to_samples(s.window_ms, model.fs), to_samples(s.step_ms, model.fs),
                                 model.n_channels)
        self.vote = MajorityVote(s.vote)
        self.pitch = PitchBins(pitch_bins, pitch_edges)
        self.rest_index = rest_index(model.class_names, rest)
        self.forearm_pitch: float | None = None
        self.first_t_ns: int | None = None
        # raw blocks not yet filtered: (index of first sample, t_ns, label, samples). Filtering
        # waits until a window completes: the filter is causal and keeps its state, so the
        # result is the same and the per-call overhead is paid once per step, not per block.
        self.pending: list[tuple[int, int, int, np.ndarray]] = []
        self.received = 0
        self.per_class: Counter[str] = Counter()
        self.decisions = 0

    def step(self, msg: Message) -> list[GestureDecision]:
        if isinstance(msg, ImuSample):
            self.forearm_pitch = msg.forearm[1]
            return []
        if isinstance(msg, EmgBlock):
            return self._emg(msg)
        return []

    def _emg(self, block: EmgBlock) -> list[GestureDecision]:
        m = self.model
        if block.samples.shape[1] != m.n_channels:
            raise ValueError(f"emg.samples: {block.samples.shape[1]} channels, the model has {m.n_channels}")
        if abs(block.fs - m.fs) > 1e-6 * m.fs:
            raise ValueError(f"emg.fs: {block.fs} Hz, the model was calibrated at {m.fs} Hz")
        if self.first_t_ns is None:
            self.first_t_ns = block.t_ns
        self.pending.append((self.received, block.t_ns, block.label, block.samples))
        self.received += len(block.samples)
        if self.received < self.windower.next_end:
            return []
        raw = self.pending[0][3] if len(self.pending) == 1 else np.concatenate([p[3] for p in self.pending])
        blocks, self.pending = self.pending, []
        out = []
        for last, window in self.windower.push(self.filter(raw)):
            if last - len(window) + 1 < self.settle:  # the filter is still settling
                continue
            start, t0, label, _ = next(b for b in reversed(blocks) if b[0] <= last)
            t_ns = t0 + int(round((last - start) * 1e9 / m.fs))
            out.append(self.decide(window, t_ns, label))
        return out

    def decide(self, window: np.ndarray, t_ns: int, label: int = -1) -> GestureDecision:
        m = self.model
        x = extract(window, m.settings.features)[None]  # one 2-D window: no batch broadcasting
        pred, conf = m.classifier.predict(x)
        confidence = min(max(float(conf[0]), 0.0), 1.0)
        idx, rejected = reject(int(pred[0]), confidence, m.settings.reject_threshold, self.rest_index)
        idx = self.vote(idx)
        r = float(rho(window)[0])  # seed 000 §IV-B: rho = ||x||, x the per-channel std
        rho_min, rho_max = m.force.range_of(idx)
        name = m.class_names[idx]
        self.per_class[name] += 1
        self.decisions += 1
        return GestureDecision(
            t_ns=t_ns, class_name=name, class_index=idx, confidence=confidence, rejected=rejected, rho=r,
            rho_norm=m.force.normalise(r, idx), rho_min=rho_min, rho_max=rho_max, pitch_bin=self.pitch(self.forearm_pitch),
            window_ms=m.settings.window_ms, model_id=m.model_id, label=label)
