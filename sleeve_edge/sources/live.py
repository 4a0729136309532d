"""Sources as streams of blocks for the agent: the sim, a recorded session, an MCAP recording.

Every source is a :class:`Source`: it yields ``Block``s (samples (n, channels),
the ground-truth label (or -1), and IMU readings as (offset in samples from
the block start, forearm, upper_arm)), may offer its own calibration data
(``training_parts``) and may be driven (``perform``: only the sim can). The
agent shell paces and stamps the blocks and asks only these questions, so a
new source needs no change to the shell.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from protocol.keys import parse_key
from protocol.messages import EmgBlock, ImuSample, decode
from protocol.schema import ProtocolError

from ..evaluation import myo_split, reps_split
from .myo_readings import load_session, session_folders
from .recording import LoadError, Session
from .reps import load_reps
from .script import Script, ScriptSegment
from .sim import Nuisances, SimSleeve


@dataclass
class Block:
    samples: np.ndarray
    label: int = -1
    imu: list[tuple[int, tuple, tuple]] = field(default_factory=list)
    t_ns: int | None = None  # the recording's own time of the first sample (mcap), else None


Parts = list[tuple[np.ndarray, int]]   # (raw EMG recording, gesture index) per calibration part


class Source(Protocol):
    """What the sleeve agent needs of a source (subclass it for the defaults)."""

    kind: str
    fs: float
    n_channels: int
    class_names: tuple[str, ...]
    warnings: Sequence[str] = ()   # problems met while reading; the agent logs each once

    def blocks(self) -> Iterator[Block]: ...

    def training_parts(self) -> tuple[Parts, str] | None:
        """Calibration data this source carries itself, and how it was got; None if none."""
        return None

    def perform(self, gesture: int, seconds: float) -> bool:
        """Have the operator hold a gesture next; False when no one can be driven (a person
        or a recording plays)."""
        return False


CHUNK_BLOCKS = 5  # sim blocks generated per model read


class SimSource(Source):
    kind = "sim"

    def __init__(self, script: Script, fs: float = 1000.0, n_channels: int = 16, block_ms: float = 10.0,
                 nuisances: Nuisances = Nuisances(), seed: int = 0, loop: bool = True):
        self.script, self.fs, self.n_channels = script, fs, n_channels
        self.class_names = script.vocabulary.names
        self.sim = SimSleeve(len(self.class_names), fs, n_channels, nuisances=nuisances, seed=seed)
        self.block = max(1, int(round(block_ms * fs / 1000)))
        self.loop = loop

    def calibration_parts(self) -> list[tuple[np.ndarray, int]]:
        """Perform the script's calibration (each gesture held in turn) and return the raw recordings."""
        segs = self.script.calibration_timeline()
        self.sim.play(segs)
        parts = []
        for seg in segs:
            x, _labels, _imu = self.sim.read(int(round(seg.duration_s * self.fs)))
            parts.append((x, seg.gesture))
        return parts

    def training_parts(self) -> tuple[Parts, str] | None:
        if self.script.calibration is None:
            return None
        return self.calibration_parts(), "from script"

    def perform(self, gesture: int, seconds: float) -> bool:
        """Interactive drive: hold this gesture next, for this long (then the script resumes)."""
        seg = ScriptSegment(gesture, seconds, (0.3, 1.0), (0.0,) * 3, (0.0,) * 3, "prompted")
        self.sim.interrupt([seg])
        return True

    def blocks(self) -> Iterator[Block]:
        """Blocks of ``block_ms``, generated CHUNK_BLOCKS at a time: the model's cost is mostly
        per call, so one read per chunk costs about what one block did. A prompt (perform())
        takes effect at the next chunk, at most CHUNK_BLOCKS blocks later."""
        b = self.block
        while True:
            if self.sim.k >= self.sim.queued_samples:
                if not self.loop and self.sim.k > 0 and self.sim.k >= self.sim.queued_samples:
                    return
                self.sim.play(self.script.timeline or self.script.calibration_timeline())
            left = -(-(self.sim.queued_samples - self.sim.k) // b) * b  # the timeline's rest, in whole blocks
            start = self.sim.k
            x, labels, imu = self.sim.read(min(CHUNK_BLOCKS * b, left))
            for o in range(0, len(x), b):
                yield Block(x[o:o + b], int(labels[o:o + b][-1]),
                            [(i - start - o, fa, ua) for i, fa, ua in imu if o <= i - start < o + b])


class SessionSource(Source):
    """A recorded session played file by file (labels from the data)."""

    kind = "dataset"

    def __init__(self, session: Session, block_ms: float = 50.0, loop: bool = False):
        self.session, self.fs, self.n_channels = session, session.fs, session.n_channels
        self.class_names = session.class_names
        self.block = max(1, int(round(block_ms * self.fs / 1000)))
        self.loop = loop

    def training_parts(self) -> tuple[Parts, str]:
        """The session's reference training split (evaluation.py)."""
        sess = self.session
        if sess.format == "reps":  # every repetition but the last trains
            reps = sorted({seg.rep for seg in sess.segments})
            split = reps_split(sess, sess.signals, False, tuple(reps[:-1]) or tuple(reps))
        else:
            split = myo_split(sess, sess.signals, False)
        return split[0], "from dataset training split"

    def blocks(self) -> Iterator[Block]:
        while True:
            for src, x in self.session.signals.items():
                labels = np.full(len(x), -1)
                for seg in self.session.segments:
                    if seg.source == src:
                        labels[seg.start:seg.stop] = seg.label
                for a in range(0, len(x) - self.block + 1, self.block):
                    yield Block(x[a:a + self.block], int(labels[a + self.block - 1]))
            if not self.loop:
                return


def open_dataset(path: str, fmt: str = "auto") -> Session:
    p = Path(path)
    if not p.exists():
        raise LoadError(f"{p}: no such file or folder")
    if fmt == "reps" or (fmt == "auto" and any(p.glob("R_*_C_*.csv"))):
        return load_reps(p)
    folders = session_folders(p)
    return load_session(folders[0])


class McapSource(Source):
    """EMG and IMU messages of one sleeve from an MCAP recording, in log order."""

    kind = "mcap"

    def __init__(self, path: str, sleeve: str | None = None, warnings: list[str] | None = None,
                 loop: bool = False):
        self.path = Path(path)
        self.loop = loop
        if not self.path.is_file():
            raise LoadError(f"{self.path}: no such file")
        self.sleeve = sleeve
        self.warnings = warnings if warnings is not None else []
        first = next((m for m in self._messages() if isinstance(m, EmgBlock)), None)
        if first is None:
            why = f" ({self.warnings[-1]})" if self.warnings else ""
            raise LoadError(f"{self.path}: no sleeve emg messages{why}")
        self.fs, self.n_channels = first.fs, first.samples.shape[1]
        self.class_names: tuple[str, ...] = ()

    def _messages(self):
        from mcap.reader import make_reader

        try:
            with open(self.path, "rb") as f:
                for _schema, channel, message in make_reader(f).iter_messages():
                    parts = parse_key(channel.topic)  # the recording's namespace may not be ours
                    if parts is None or parts.kind != "sleeve" or parts.stream not in ("emg", "imu"):
                        continue
                    if self.sleeve and parts.id != self.sleeve:
                        continue
                    try:
                        yield decode(message.data)
                    except ProtocolError as e:
                        self.warnings.append(f"{self.path}: {channel.topic} at log time {message.log_time}: {e}")
        except Exception as e:  # the mcap reader raises its own error types for a damaged file
            self.warnings.append(f"{self.path}: stopped reading ({type(e).__name__}: {e})")

    def blocks(self) -> Iterator[Block]:
        """EMG blocks with the IMU samples logged before each (a sleeve sends a block's IMU after
        its EMG, and joins EMG blocks: emg_batch.py); a loop shifts times past the last block."""
        offset = 0
        while True:
            pending_imu: list[ImuSample] = []
            first = end = None
            for m in self._messages():
                if isinstance(m, ImuSample):
                    pending_imu.append(m)
                elif isinstance(m, EmgBlock):
                    if m.samples.shape[1] != self.n_channels or m.fs != self.fs:
                        self.warnings.append(f"{self.path}: emg block at t_ns {m.t_ns} has {m.samples.shape[1]} "
                                             f"channels at {m.fs} Hz, the recording starts with "
                                             f"{self.n_channels} at {self.fs} Hz; block skipped")
                        continue
                    # each IMU sample at its own time inside the block (one logged before it: at its start)
                    last = len(m.samples) - 1
                    imu = [(min(last, max(0, round((s.t_ns - m.t_ns) * m.fs / 1e9))), s.forearm, s.upper_arm)
                           for s in pending_imu]
                    pending_imu = []
                    first = m.t_ns if first is None else first
                    end = m.t_ns + int(len(m.samples) * 1e9 / m.fs)
                    yield Block(m.samples, m.label, imu, t_ns=m.t_ns + offset)
            if not self.loop or end is None:
                return
            offset += end - first
