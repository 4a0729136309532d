"""The simulated BioSleeve: 16 EMG channels at 1 kHz and two IMUs at 100 Hz, driven by a timeline.

EMG is band-limited noise whose per-channel amplitude follows the held
gesture's muscle-activation pattern, scaled by force, with smooth onsets.
Each gesture activates a primary and a secondary muscle; each muscle is its
own noise source, seen by the ring of electrodes around the forearm through a
Gaussian footprint of width ``spread`` channels (volume conduction, so
neighbouring channels are correlated). Neighbouring gestures overlap, so
they are not trivially separable.
With ``anatomy=True`` the muscles sit where a forearm has them instead of at a seeded
rotation: the finger flexors (fist's primary muscle, seed 001's FDS) under electrode
``FLEXOR_ELECTRODE`` on the volar side and the wrist extensors (wrist_extension's, EDC)
under ``EXTENSOR_ELECTRODE`` on the dorsal side, half the ring away; the Gaussian
footprint is their crosstalk onto the neighbouring electrodes.
Nuisances (each switchable): sensor noise, mains hum, motion artefacts, slow
fatigue, electrode shift, slow amplitude wander and IMU yaw drift.

Pure and deterministic: everything is a function of the sample index and the
seed; the shell decides how samples map to wall-clock time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from .script import ScriptSegment

FLEXOR_ELECTRODE = 3.0  # fist (gesture 1) primary, with anatomy
# gestures are spaced n_channels / (n_gestures - 1) apart: wrist_extension (gesture 9) lands
# 8 spacings on, 8.53 channels away on a 16-electrode ring: the dorsal side
EXTENSOR_GESTURE = 9


@dataclass(frozen=True)
class Nuisances:
    sensor_noise: float = 0.03      # white noise, in units of a full-force activation
    mains_hum: float = 0.05         # 50 Hz amplitude
    mains_hz: float = 50.0
    motion_rate_hz: float = 0.1     # artefact events per second
    motion_amplitude: float = 0.6
    fatigue_per_min: float = 0.08   # amplitude gain drift per minute of use
    # the three amplitude nuisances are calibrated together against real recordings: with them
    # the default pipeline's held-out accuracy on 16 gestures (seeds 0-2) is 96.3 % (96.9 % with
    # anatomy), against its 96 % on the real myo-readings (docs/sleeve_edge.md; a slow test holds it)
    electrode_shift: float = 0.45   # channels: the sleeve slowly slips around the forearm (10 min period)
    wander: float = 0.27            # slow per-channel log-amplitude wander (std)
    force_jitter: float = 0.18      # per-hold force tremor (fraction)
    yaw_drift_deg_s: float = 0.05

    @classmethod
    def off(cls) -> Nuisances:
        return cls(0.0, 0.0, 50.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class SimSleeve:
    def __init__(self, n_gestures: int = 16, fs: float = 1000.0, n_channels: int = 16, imu_hz: float = 100.0,
                 nuisances: Nuisances = Nuisances(), seed: int = 0, spread: float = 2.0,
                 anatomy: bool = False):
        self.n_gestures, self.fs, self.n_channels, self.imu_hz = n_gestures, fs, n_channels, imu_hz
        self.nz, self.spread = nuisances, spread
        self.rng = np.random.default_rng(seed)
        self.k = 0  # samples generated so far
        self.timeline: list[ScriptSegment] = []
        self.seg_ends = np.zeros(0)
        rot = self.rng.uniform(0, n_channels)
        if anatomy:
            rot = FLEXOR_ELECTRODE  # fist (g = 1) sits at it
        self.primary = np.array([(rot + (g - 1) * n_channels / max(n_gestures - 1, 1)) % n_channels
                                 for g in range(n_gestures)])
        self.flexor_electrode = int(round(self.primary[1])) % n_channels
        self.extensor_electrode = int(round(self.primary[EXTENSOR_GESTURE % n_gestures])) % n_channels
        self.secondary = (self.primary + 5 + 3 * (np.arange(n_gestures) % 3)) % n_channels
        if anatomy:  # a fist and a wrist extension recruit within their own group, not across the arm
            for g in (1, EXTENSOR_GESTURE % n_gestures):
                self.secondary[g] = (self.primary[g] + 1.5) % n_channels
        self.sec_weight = 0.35 + 0.3 * self.rng.random(n_gestures)
        hi = min(300.0, 0.45 * fs)
        self.sos = signal.butter(4, [min(30.0, hi / 2), hi], btype="bandpass", fs=fs, output="sos")
        self.n_sources = 2 * n_gestures  # a primary and a secondary muscle per gesture
        self.zi = np.zeros((self.sos.shape[0], 2, self.n_sources + n_channels))
        self.amp = np.zeros(self.n_sources)
        self.tau_onset = 0.06                 # s, first-order muscle onset
        self.wander_state = np.zeros(self.n_sources)
        self.hum_phase = self.rng.uniform(0, 2 * np.pi, n_channels)
        self.hum_gain = self.rng.uniform(0.5, 1.5, n_channels)
        self.motion_left = 0
        self.motion_w = np.zeros(n_channels)
        self.motion_len = 1
        self.jitter = 1.0
        self.jitter_seg = -1
        self.arm = np.zeros(6)
        self.next_imu = 0

    # -- driving -----------------------------------------------------------
    def play(self, segments: list[ScriptSegment] | tuple[ScriptSegment, ...]) -> None:
        """Queue segments after what is already queued."""
        self.timeline.extend(segments)
        ends = np.cumsum([s.duration_s for s in self.timeline]) * self.fs
        self.seg_ends = ends

    def interrupt(self, segments: list[ScriptSegment]) -> None:
        """Cut the timeline at the current sample and play these segments next."""
        done = self.timeline[: int(self._segment_at(np.array([self.k]))[0]) + 1] if self.timeline else []
        if done:
            start = self.seg_ends[len(done) - 2] if len(done) > 1 else 0.0
            last = done[-1]
            done[-1] = ScriptSegment(last.gesture, max((self.k - start) / self.fs, 1e-9), last.force,
                                     last.forearm, last.upper_arm, last.note)
        self.timeline = []
        self.play([*done, *segments])

    @property
    def queued_samples(self) -> int:
        return int(self.seg_ends[-1]) if len(self.seg_ends) else 0

    def _segment_at(self, k: np.ndarray) -> np.ndarray:
        return np.minimum(np.searchsorted(self.seg_ends, k, side="right"), len(self.timeline) - 1)

    # -- the model ---------------------------------------------------------
    def footprints(self, shift: float) -> np.ndarray:
        """(n_sources, n_channels): how strongly each electrode sees each muscle."""
        ch = np.arange(self.n_channels)[None, :]
        centers = np.concatenate((self.primary, self.secondary))
        d = np.abs(ch - (centers[:, None] + shift)) % self.n_channels
        d = np.minimum(d, self.n_channels - d)
        return np.exp(-0.5 * (d / self.spread) ** 2)

    def activations(self) -> np.ndarray:
        """(n_gestures, n_sources) muscle activation of each gesture at full force; rest (0) is silent."""
        g = np.arange(self.n_gestures)
        act = np.zeros((self.n_gestures, self.n_sources))
        act[g, g] = 1.0
        act[g, self.n_gestures + g] = self.sec_weight
        act[0] = 0.0
        return act

    def read(self, n: int) -> tuple[np.ndarray, np.ndarray, list[tuple[int, tuple, tuple]]]:
        """The next n samples: (emg (n, ch) float32, labels (n,), imu [(sample index, forearm, upper_arm)])."""
        if not self.timeline:
            raise RuntimeError("nothing to play: call play() with a timeline first")
        k = self.k + np.arange(n)
        t = k / self.fs
        seg_idx = self._segment_at(k)
        labels = np.array([self.timeline[i].gesture for i in seg_idx])
        force = self._force(k, seg_idx)
        nz = self.nz
        shift = nz.electrode_shift * np.sin(2 * np.pi * t[-1] / 600.0)
        target = self.activations()[labels] * force[:, None]
        target *= 1.0 + nz.fatigue_per_min * t[-1] / 60.0
        a = 1.0 / (self.tau_onset * self.fs)
        amp, _ = signal.lfilter([a], [1, -(1 - a)], target, axis=0, zi=(self.amp * (1 - a))[None])
        self.amp = amp[-1]
        wander = self._wander(n)
        noise = self.rng.standard_normal((n, self.n_sources + self.n_channels))
        carrier, self.zi = signal.sosfilt(self.sos, noise, axis=0, zi=self.zi)
        muscles = carrier[:, :self.n_sources] * 2.0 * amp * np.exp(wander)
        emg = muscles @ self.footprints(shift) + 0.04 * carrier[:, self.n_sources:]  # + resting tone
        emg += nz.sensor_noise * self.rng.standard_normal(emg.shape)
        emg += nz.mains_hum * self.hum_gain * np.sin(2 * np.pi * nz.mains_hz * t[:, None] + self.hum_phase)
        emg += self._motion(n)
        imu = self._imu(k, t, seg_idx)
        self.k += n
        return emg.astype(np.float32), labels, imu

    def _force(self, k: np.ndarray, seg_idx: np.ndarray) -> np.ndarray:
        starts = np.concatenate(([0.0], self.seg_ends))[seg_idx]
        frac = np.clip((k - starts) / np.maximum(self.seg_ends[seg_idx] - starts, 1), 0, 1)
        f0 = np.array([self.timeline[i].force[0] for i in seg_idx])
        f1 = np.array([self.timeline[i].force[1] for i in seg_idx])
        if seg_idx[-1] != self.jitter_seg:  # one tremor level per hold
            self.jitter_seg = int(seg_idx[-1])
            self.jitter = 1.0 + self.nz.force_jitter * self.rng.standard_normal()
        return np.clip((f0 + (f1 - f0) * frac) * self.jitter, 0.05, 1.5)

    def _wander(self, n: int) -> np.ndarray:
        """(n, n_sources) log-amplitude: Ornstein-Uhlenbeck per muscle, time constant 2 s, 10 ms steps.

        Stepped on a fixed 10 ms grid of sample indices, so the signal does not depend on how
        the caller cuts it into reads.
        """
        out = np.empty((n, self.n_sources))
        tick = max(1, int(self.fs / 100))
        a = 0.01 / 2.0
        for i in range(n):
            if (self.k + i) % tick == 0:
                self.wander_state += -a * self.wander_state + np.sqrt(2 * a) * self.nz.wander * \
                    self.rng.standard_normal(self.n_sources)
            out[i] = self.wander_state
        return out

    def _motion(self, n: int) -> np.ndarray:
        out = np.zeros((n, self.n_channels))
        if self.nz.motion_rate_hz <= 0:
            return out
        i = 0
        while i < n:
            if self.motion_left > 0:
                m = min(self.motion_left, n - i)
                ph = (self.motion_len - self.motion_left + np.arange(m)) / self.motion_len
                out[i:i + m] = np.sin(np.pi * ph)[:, None] * self.motion_w
                self.motion_left -= m
                i += m
            elif self.rng.random() < self.nz.motion_rate_hz * (n - i) / self.fs:
                self.motion_len = self.motion_left = int(0.25 * self.fs)
                self.motion_w = self.nz.motion_amplitude * self.rng.uniform(-1, 1, self.n_channels)
            else:
                break
        return out

    def _imu(self, k: np.ndarray, t: np.ndarray, seg_idx: np.ndarray) -> list[tuple[int, tuple, tuple]]:
        out = []
        step = self.fs / self.imu_hz
        while self.next_imu <= k[-1]:
            j = int(self.next_imu) - int(k[0])
            seg = self.timeline[seg_idx[j]]
            target = np.array((*seg.forearm, *seg.upper_arm))
            self.arm += (target - self.arm) * min(1.0, 1.0 / (0.2 * self.imu_hz))  # 0.2 s to settle
            ang = self.arm + 0.3 * self.rng.standard_normal(6)
            ang[2] += self.nz.yaw_drift_deg_s * t[j]
            ang[5] += self.nz.yaw_drift_deg_s * t[j]
            for i in (0, 2, 3, 5):
                ang[i] = (ang[i] + 180.0) % 360.0 - 180.0
            ang[[1, 4]] = np.clip(ang[[1, 4]], -90.0, 90.0)
            out.append((int(self.next_imu), tuple(ang[:3]), tuple(ang[3:])))
            self.next_imu += step
        return out
