"""`sleevelink bench edge [--json OUT]`: per-window compute and streaming speed at the default settings.

A model is calibrated on the simulated sleeve (6 s per gesture, as seed 000),
then a simulated stream is pushed through the pure core (EdgeCore) in 10 ms
blocks: filter + windows + features + classifier + force. Reported for 16
channels at 1 kHz (16 gestures) and 8 channels at 200 Hz (8 gestures, the Myo
shape): per-window latency p50 / p99 and how many times faster than real time
one core runs the streaming path. BLAS is held to one thread.

Beside it, in the same run on the same calibration and stream, the peer: the
plain pipeline a user would write with scipy and scikit-learn at the same window
and step (causal ``sosfilt`` with its state carried block to block, the same
band-pass and notch, per-channel std and waveform length, a standardised
``sklearn.svm.SVC``, one ``predict`` per window). ``peer_realtime_factor`` is its
speed and ``ratio_to_peer`` the edge core's over it: a ratio, so a slow or busy
machine does not change what it says.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from scipy import signal
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from protocol.messages import EmgBlock
from runtime.json_file import json_out, write_json

from .calibration import calibrate
from .core import EdgeCore
from .filters import design, settle_samples
from .settings import DEFAULTS
from .sources.script import ScriptSegment
from .sources.sim import SimSleeve

CONFIGS = {"16ch_1khz": (16, 1000.0, 16), "8ch_200hz": (8, 200.0, 8)}
Z = (0.0, 0.0, 0.0)


def bench_config(n_ch: int, fs: float, n_gestures: int, stream_s: float) -> dict:
    sim = SimSleeve(n_gestures, fs, n_ch, seed=1)
    cal = [ScriptSegment(g, 6.0, (0.3, 1.0), Z, Z) for g in range(n_gestures)]
    rng = np.random.default_rng(2)
    n_hold = int(np.ceil(stream_s / 2.0))
    sim.play(cal + [ScriptSegment(int(g), 2.0, (0.6, 0.6), Z, Z) for g in rng.integers(0, n_gestures, n_hold)])
    parts = [(sim.read(int(6.0 * fs))[0], g) for g in range(n_gestures)]
    names = tuple(f"g{i}" for i in range(n_gestures))
    model = calibrate(parts, fs, names, DEFAULTS, "bench")
    stream = sim.read(int(stream_s * fs))[0]
    block = max(1, int(round(0.010 * fs)))

    # per-window latency: one window's features + classification + force, as the core does it
    core = EdgeCore(model)
    length = core.windower.length
    lat = []
    for a in range(0, min(len(stream) - length, int(20 * fs)), core.windower.step):
        w = stream[a:a + length].astype(np.float64)
        t0 = time.perf_counter()
        core.filter(w[-core.windower.step:])  # the step of new samples the window brings
        core.decide(w, 0)
        lat.append(time.perf_counter() - t0)
    # streaming: everything, block by block, through step(); the peer takes the same blocks,
    # the two interleaved second by second so both see the same load on a shared machine
    core = EdgeCore(model)
    peer = PeerPipeline(parts, fs, length, core.windower.step)
    wall = peer_wall = 0.0
    n_dec = 0
    starts = list(range(0, len(stream) - block + 1, block))
    per_s = max(1, int(fs / block))
    for c in range(0, len(starts), per_s):
        chunk = [(a, stream[a:a + block]) for a in starts[c:c + per_s]]
        t0 = time.perf_counter()
        for a, x in chunk:
            n_dec += len(core.step(EmgBlock(t_ns=int(a * 1e9 / fs), fs=fs, samples=x)))
        t1 = time.perf_counter()
        for _a, x in chunk:
            peer.push(x)
        wall, peer_wall = wall + t1 - t0, peer_wall + time.perf_counter() - t1
    lat_ms = np.array(lat) * 1000
    peer_rtf = stream_s / peer_wall
    return {
        "channels": n_ch, "fs": fs, "gestures": n_gestures, "n_support_vectors": int(len(model.classifier.sv))
        if hasattr(model.classifier, "sv") else None,
        "window_latency_p50_ms": float(np.percentile(lat_ms, 50)),
        "window_latency_p99_ms": float(np.percentile(lat_ms, 99)),
        "windows_timed": len(lat), "stream_s": stream_s, "decisions": n_dec,
        "realtime_factor": stream_s / wall, "cv_accuracy": model.report["cv_accuracy"],
        "peer_realtime_factor": peer_rtf, "peer_decisions": peer.decisions,
        "ratio_to_peer": stream_s / wall / peer_rtf,
    }


def peer_features(w: np.ndarray) -> np.ndarray:
    """Per-channel standard deviation and waveform length of one (samples, channels) window."""
    return np.concatenate([w.std(axis=0), np.abs(np.diff(w, axis=0)).sum(axis=0)])


class PeerPipeline:
    """The scipy + scikit-learn pipeline at the same window and step, trained on the same
    calibration, fed block by block as a live stream."""

    def __init__(self, parts, fs: float, window: int, step: int):
        self.sos = design(fs, DEFAULTS.filter)
        self.window, self.step = window, step
        settle = settle_samples(fs)
        X, y = [], []
        for raw, g in parts:
            f = signal.sosfilt(self.sos, raw, axis=0)
            for a in range(settle, len(f) - window + 1, step):
                X.append(peer_features(f[a:a + window]))
                y.append(g)
        self.clf = make_pipeline(StandardScaler(), SVC(kernel="rbf", gamma="scale")).fit(np.array(X), np.array(y))
        n_ch = parts[0][0].shape[1]
        self.zi = np.zeros((self.sos.shape[0], 2, n_ch))
        self.buf = np.zeros((window, n_ch))
        self.seen, self.due, self.decisions = 0, window + settle, 0

    def push(self, block: np.ndarray) -> None:
        x, self.zi = signal.sosfilt(self.sos, block, axis=0, zi=self.zi)
        self.buf = np.concatenate([self.buf[len(x):], x])
        self.seen += len(x)
        while self.seen >= self.due:  # a decision every step once the first window is full
            self.clf.predict(peer_features(self.buf)[None])
            self.decisions += 1
            self.due += self.step


def reference_us(n: int = 20000) -> float:
    """The cost of one trivial numpy call on this machine now: a yardstick for a shared, noisy host."""
    a = np.ones((240, 16))
    t0 = time.perf_counter()
    for _ in range(n):
        a.sum()
    return (time.perf_counter() - t0) / n * 1e6


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="sleevelink bench edge", description=__doc__.splitlines()[0])
    p.add_argument("--json", type=json_out, metavar="OUT")
    p.add_argument("--stream-s", type=float, default=60.0, help="seconds of signal streamed per configuration")
    args = p.parse_args(argv)
    out = {"settings": DEFAULTS.to_dict(), "controller_delay_ms_at_p99": None, "configs": {},
           "load_average_1min": os.getloadavg()[0], "cpu_count": os.cpu_count()}
    with threadpool_limits(1):
        out["reference_numpy_sum_us"] = reference_us()
        for name, (n_ch, fs, n_g) in tqdm(CONFIGS.items(), desc="bench edge", file=sys.stderr):
            out["configs"][name] = bench_config(n_ch, fs, n_g, args.stream_s)
    c16, c8 = out["configs"]["16ch_1khz"], out["configs"]["8ch_200hz"]
    out.update({
        "window_latency_p50_ms": c16["window_latency_p50_ms"], "window_latency_p99_ms": c16["window_latency_p99_ms"],
        "window_latency_p50_ms_8ch_200hz": c8["window_latency_p50_ms"],
        "window_latency_p99_ms_8ch_200hz": c8["window_latency_p99_ms"],
        "realtime_factor_16ch_1khz": c16["realtime_factor"], "realtime_factor_8ch_200hz": c8["realtime_factor"],
        "peer_realtime_factor": c16["peer_realtime_factor"], "ratio_to_peer": c16["ratio_to_peer"],
        "peer_realtime_factor_8ch_200hz": c8["peer_realtime_factor"],
        "ratio_to_peer_8ch_200hz": c8["ratio_to_peer"],
        "controller_delay_ms_at_p99": DEFAULTS.delay_ms(max(c16["window_latency_p99_ms"], c8["window_latency_p99_ms"])),
    })
    for name, c in out["configs"].items():
        print(f"{name:<10} window latency p50 {c['window_latency_p50_ms']:.3f} ms  p99 {c['window_latency_p99_ms']:.3f} ms"
              f"  streaming {c['realtime_factor']:.0f}x real time  ({c['n_support_vectors']} support vectors);"
              f"  scipy + sklearn peer {c['peer_realtime_factor']:.0f}x, ratio_to_peer {c['ratio_to_peer']:.2f}")
    print(f"controller delay at the p99 compute: {out['controller_delay_ms_at_p99']:.1f} ms")
    print(f"host: load average {out['load_average_1min']:.2f} on {out['cpu_count']} cores; one numpy sum of a "
          f"240x16 array took {out['reference_numpy_sum_us']:.2f} us")
    if args.json:
        write_json(args.json, out)
    return 0
