"""`--source lsl:type=EMG` or `lsl:name=NAME`: EMG (and IMU) from a Lab Streaming Layer stream.

The stream is resolved by one property (type, name, source_id or hostname),
an inlet opened with clock synchronisation and dejitter (liblsl's
``time_correction`` is applied to every timestamp, then a running linear fit
removes network jitter), and chunks pulled as they come. Timestamps are on
LSL's clock (``local_clock``, a monotonic clock); one offset to the project's
clock (``time.time_ns``), measured once when the inlet opens, maps them, so
stamps never jump while the stream runs.

The optional IMU stream (``--imu-source lsl:type=IMU``) is read by channel
label from the stream's XML description: roll/pitch/yaw in degrees (3, or 6
with the upper arm after the forearm), or an accelerometer (labels starting
``acc``) whose tilt gives roll and pitch.

When nothing arrives within a poll, the source yields an empty block: time
passes for the stream-health check even when the stream is silent. After
``REOPEN_AFTER_S`` of silence the inlet is opened afresh on the same stream, and
it recovers by itself when an outlet with the same source id comes back: the
old inlet would recover too, but its dejitter fit carries over, and on a loaded
machine it stamped the returning outlet's samples as if they followed the gone
one's last, seconds early (they passed for samples taken during the loss).
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np

from .live import Block, Source
from .orientation import accel_angles
from .recording import LoadError

PROPS = ("type", "name", "source_id", "hostname")
POLL_S = 0.02
REOPEN_AFTER_S = 1.0  # silent this long: a fresh inlet (the health check has declared the loss by then)


def parse_spec(spec: str) -> tuple[str, str]:
    """'type=EMG' -> ('type', 'EMG')."""
    prop, sep, value = spec.partition("=")
    if not sep or prop not in PROPS or not value:
        raise ValueError(f"lsl:{spec}: expected lsl:PROP=VALUE with PROP one of {', '.join(PROPS)}")
    return prop, value


def _pylsl():
    try:
        import pylsl
    except ImportError as e:  # pragma: no cover - pylsl is a dependency
        raise LoadError(f"lsl source: pylsl is not installed ({e})") from None
    return pylsl


def channel_labels(info) -> list[str]:
    labels, ch = [], info.desc().child("channels").child("channel")
    while not ch.empty():
        labels.append(ch.child_value("label"))
        ch = ch.next_sibling()
    return labels


def resolve(spec: str, timeout: float):
    pylsl = _pylsl()
    prop, value = parse_spec(spec)
    found = pylsl.resolve_byprop(prop, value, 1, timeout)
    if not found:
        raise LoadError(f"lsl:{spec}: no LSL stream with {prop} {value!r} found within {timeout:g} s")
    return found[0]


def new_inlet(info):
    """An inlet on a resolved stream, with clock sync, dejitter and recovery; connects lazily."""
    pylsl = _pylsl()
    flags = pylsl.proc_clocksync | pylsl.proc_dejitter | pylsl.proc_monotonize
    return pylsl.StreamInlet(info, max_buflen=30, recover=True, processing_flags=flags)


def open_inlet(info):
    """An inlet and the stream's full info (its XML description: channel labels)."""
    inlet = new_inlet(info)
    return inlet, inlet.info(timeout=5.0)


def clock_offset_ns() -> int:
    """Project clock minus LSL's clock, from the closest of a few paired readings."""
    pylsl = _pylsl()
    best = None
    for _ in range(5):
        a = time.time_ns()
        lsl = pylsl.local_clock()
        b = time.time_ns()
        if best is None or b - a < best[0]:
            best = (b - a, (a + b) // 2 - int(lsl * 1e9))
    return best[1]


class ImuReader:
    """Arm angles from an LSL IMU stream, by channel label."""

    def __init__(self, spec: str, timeout: float):
        self.inlet, info = open_inlet(resolve(spec, timeout))
        labels = [label.lower() for label in channel_labels(info)]
        n = info.channel_count()
        acc = [i for i, label in enumerate(labels) if label.startswith("acc")]
        if len(acc) >= 3:
            self.mode, self.cols = "accel", acc[:3]
        elif n in (3, 6):
            self.mode, self.cols = "angles", list(range(n))
        else:
            raise LoadError(f"lsl:{spec}: {n} channels labelled {labels}: expected roll/pitch/yaw "
                            "(3, or 6 with the upper arm) or accelerometer channels labelled acc*")

    def pull(self) -> list[tuple[float, tuple, tuple]]:
        """(LSL time, forearm rpy, upper-arm rpy) of every sample waiting."""
        chunk, ts = self.inlet.pull_chunk(timeout=0.0)
        if not ts:
            return []
        x = np.asarray(chunk, dtype=np.float64)[:, self.cols]
        if self.mode == "accel":
            fa, ua = accel_angles(x), np.zeros((len(x), 3))
        else:
            fa, ua = x[:, :3], (x[:, 3:6] if x.shape[1] == 6 else np.zeros((len(x), 3)))
        return [(t, tuple(map(float, f)), tuple(map(float, u))) for t, f, u in zip(ts, fa, ua)]


class LslSource(Source):
    kind = "lsl"
    live = True

    def __init__(self, spec: str, imu_spec: str | None = None, timeout: float = 10.0):
        self.spec = spec
        self.resolved = resolve(spec, timeout)
        self.inlet, info = open_inlet(self.resolved)
        self.reopened = 0
        self.opening = False
        self.fs = float(info.nominal_srate())
        self.n_channels = int(info.channel_count())
        if self.fs <= 0:
            raise LoadError(f"lsl:{spec}: stream {info.name()!r} has an irregular rate; EMG needs a nominal rate")
        self.stream_name, self.source_id = info.name(), info.source_id()
        self.labels = channel_labels(info)
        self.class_names: tuple[str, ...] = ()
        self.imu = ImuReader(imu_spec.partition(":")[2], timeout) if imu_spec else None
        self.offset_ns = clock_offset_ns()
        self.warnings: list[str] = []

    def describe(self) -> dict:
        return {"stream": self.stream_name, "source_id": self.source_id, "channel_labels": self.labels,
                "clock_offset_ns": self.offset_ns, "inlet_reopened": self.reopened}

    def reopen(self) -> None:
        """A fresh inlet on the same stream: no timestamp history from before the silence. It
        is opened by polls (``_opened``): a pull on an inlet not yet open would wait for it."""
        self.inlet.close_stream()
        self.inlet = new_inlet(self.resolved)
        self.reopened += 1
        self.opening = True

    def _opened(self) -> bool:
        try:
            self.inlet.open_stream(timeout=POLL_S)
        except RuntimeError:  # pylsl's TimeoutError or LostError: not open yet
            return False
        self.opening = False
        return True

    def blocks(self) -> Iterator[Block]:
        empty = np.zeros((0, self.n_channels), dtype=np.float32)
        silent_since = None
        while True:
            if self.opening and not self._opened():
                yield Block(empty)
                continue
            chunk, ts = self.inlet.pull_chunk(timeout=POLL_S, max_samples=1024)
            if not ts:
                now = time.monotonic()
                silent_since = silent_since or now
                if now - silent_since >= REOPEN_AFTER_S:
                    self.reopen()
                    silent_since = None
                yield Block(empty)
                continue
            silent_since = None
            x = np.asarray(chunk, dtype=np.float32).reshape(len(ts), self.n_channels)
            t0 = ts[0]
            imu = []
            if self.imu is not None:
                imu = [(int(round((t - t0) * self.fs)), fa, ua) for t, fa, ua in self.imu.pull()]
            yield Block(x, -1, imu, t_ns=int(round(t0 * 1e9)) + self.offset_ns)
