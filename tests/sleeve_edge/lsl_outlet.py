"""A test's LSL outlet: streams the test part of a real recorded myo-readings session in real time.

    python tests/sleeve_edge/lsl_outlet.py SESSION_DIR --start I --stop J [--name N] [--source-id S]

The stream (``recorded_test_part``) is the session's test part in the reference split
(SOURCE.md): the last third of the rest file, then each gesture file from its
5th repetition to its end. Samples I..J-1 are pushed in chunks of ``CHUNK``
at the recording's rate, each stamped with its own time on LSL's clock. The
outlet prints one JSON line when the first sample goes out
(``{"start": I, "t0_ns": ...}``: the project-clock time of sample I) and one
when it stops (``{"stop": J, "t_ns": ...}``), then exits: the stream is gone.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from sleeve_edge.evaluation import _is_rest_file  # noqa: E402
from sleeve_edge.sources.myo_readings import load_session  # noqa: E402

CHUNK = 10


def recorded_test_part(folder: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(samples, label per sample, True where the sample is in the offline test part, fs)."""
    sess = load_session(folder)
    xs, labels, scored = [], [], []
    for src, x in sess.signals.items():
        segs = [s for s in sess.segments if s.source == src]
        lab = np.zeros(len(x), dtype=int)
        test = np.zeros(len(x), dtype=bool)
        if _is_rest_file(src):
            cut = int(round(len(x) * 2 / 3))
            start, test[cut:] = cut, True
        else:
            start = min(s.start for s in segs if s.rep >= 5)
            for s in segs:
                lab[s.start:s.stop] = s.label
                if s.label != 0 and s.rep >= 5:
                    test[s.start:s.stop] = True
        xs.append(x[start:])
        labels.append(lab[start:])
        scored.append(test[start:])
    return np.concatenate(xs), np.concatenate(labels), np.concatenate(scored), sess.fs


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("session", type=Path)
    p.add_argument("--start", type=int, default=0)
    p.add_argument("--stop", type=int, default=-1)
    p.add_argument("--name", default="test-sleeve")
    p.add_argument("--source-id", default="test-sleeve-emg")
    a = p.parse_args()
    import pylsl

    x, _labels, _scored, fs = recorded_test_part(a.session)
    stop = len(x) if a.stop < 0 else min(a.stop, len(x))
    info = pylsl.StreamInfo(a.name, "EMG", x.shape[1], fs, "float32", a.source_id)
    chans = info.desc().append_child("channels")
    for c in range(x.shape[1]):
        ch = chans.append_child("channel")
        ch.append_child_value("label", f"emg{c + 1}")
        ch.append_child_value("type", "EMG")
    outlet = pylsl.StreamOutlet(info, CHUNK)
    # an inlet opened before the first push gets every sample: wait (bounded) for the consumer
    outlet.wait_for_consumers(30.0)
    offset = time.time_ns() - int(pylsl.local_clock() * 1e9)
    t0 = pylsl.local_clock() + 0.05
    print(json.dumps({"start": a.start, "t0_ns": int(t0 * 1e9) + offset, "fs": fs}), flush=True)
    for i in range(a.start, stop, CHUNK):
        j = min(i + CHUNK, stop)
        due = t0 + (j - 1 - a.start) / fs  # the chunk's last sample is taken at this time
        wait = due - pylsl.local_clock()
        if wait > 0:
            time.sleep(wait)
        outlet.push_chunk(x[i:j].tolist(), due)  # the stamp of the chunk's last sample
    print(json.dumps({"stop": stop, "t_ns": time.time_ns()}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
