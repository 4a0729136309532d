"""What each stream gets from Zenoh, and what the recorder promises for it: one table.

When the CPU or the network is short, the control path goes first and what gives way is,
in order, physics catch-up, rendering, then telemetry rate and recording resolution
(docs/ARCHITECTURE.md, "Quality of service"). Zenoh gives the means:

- ``priority``: a separate transmission queue per priority, the higher drained first, so
  an e-stop or a command never waits behind a burst of EMG or robot states;
- ``congestion``: ``block`` waits for room in the queue, ``drop`` discards the sample
  (after Zenoh's short wait) rather than stall the publisher;
- ``express``: sent at once instead of batched with what follows (latency-bound streams);
- ``reliable``: retransmitted by the link (every stream here is).

The recorder's promise follows: a ``block`` stream is recorded ``lossless``; a ``drop``
stream is recorded with its ``drops counted`` (each receiver counts the gaps in the
publisher's sequence numbers per key, ``dropped_by_key`` in its status), so a recording
says where it is thinner and never silently loses a sample. The load test
(tests/multihost/test_load.py) asserts exactly these promises.

Names are Zenoh's (``zenoh.Priority`` members in lower case); the runtime maps them
(runtime/agent.py), so the contract needs no Zenoh import.
"""

from __future__ import annotations

from dataclasses import dataclass

LOSSLESS = "lossless"
DROPS_COUNTED = "drops counted"


@dataclass(frozen=True)
class StreamQos:
    priority: str
    congestion: str           # "block" | "drop"
    express: bool
    reliable: bool = True

    @property
    def recorder(self) -> str:
        """What the recorder promises for the stream."""
        return LOSSLESS if self.congestion == "block" else DROPS_COUNTED


# stream (protocol.keys.STREAM_TYPES' values, and "estop") -> its quality of service
QOS: dict[str, StreamQos] = {
    "estop": StreamQos("real_time", "block", express=True),
    "robot_cmd": StreamQos("interactive_high", "drop", express=True),
    "gesture": StreamQos("interactive_high", "block", express=True),
    "feedback": StreamQos("interactive_low", "block", express=True),
    "robot_event": StreamQos("interactive_low", "block", express=True),
    "interpreter_state": StreamQos("data_high", "block", express=False),
    "perception": StreamQos("data", "block", express=False),
    "emg": StreamQos("data_low", "drop", express=False),
    "imu": StreamQos("data_low", "drop", express=False),
    "robot_state": StreamQos("data_low", "drop", express=False),
}
# anything else (benchmarks' own keys, status replies): Zenoh's defaults
DEFAULT_QOS = StreamQos("data", "block", express=False)
PRIORITIES = ("real_time", "interactive_high", "interactive_low", "data_high", "data", "data_low", "background")


def qos_of(stream: str | None) -> StreamQos:
    return QOS.get(stream or "", DEFAULT_QOS)


def counts_drops(stream: str | None) -> bool:
    return qos_of(stream).recorder == DROPS_COUNTED


def table_rows() -> list[tuple[str, str, str, str, str, str]]:
    """(stream, priority, reliability, congestion, express, recorder) per stream, as docs show it."""
    return [(s, q.priority, "reliable" if q.reliable else "best effort", q.congestion,
             "yes" if q.express else "no", q.recorder) for s, q in QOS.items()]
