"""`--source brainflow:BOARD[,serial_port=...,mac_address=...]`: EMG and IMU from a BrainFlow board.

BOARD is a BrainFlow board name (``synthetic``, ``cyton``, ``ganglion``,
``mindrove_wifi``, ...; any ``BoardIds`` member, case and dashes free) or its
number. The EMG channels, the sample rate, the timestamp column and the
accelerometer / gyroscope channels come from BrainFlow's board descriptors
(``BoardShim.get_emg_channels`` ...). The timestamps are UNIX seconds taken by
BrainFlow as samples arrive from the board, the project's clock, so they are
used as they are. The accelerometer's tilt gives the forearm's roll and pitch.

When nothing arrives within a poll the source yields an empty block, so the
stream-health check sees time pass on a silent board.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np

from .live import Block, Source
from .orientation import accel_angles
from .recording import LoadError

POLL_S = 0.02
PARAMS = ("serial_port", "mac_address", "ip_address", "ip_port", "ip_protocol", "serial_number",
          "other_info", "timeout", "file")
INT_PARAMS = ("ip_port", "ip_protocol", "timeout")


def parse_spec(spec: str) -> tuple[str, dict[str, str]]:
    """'cyton,serial_port=/dev/ttyUSB0' -> ('cyton', {'serial_port': '/dev/ttyUSB0'})."""
    board, *rest = spec.split(",")
    params = {}
    for item in rest:
        k, sep, v = item.partition("=")
        if not sep or k not in PARAMS:
            raise ValueError(f"brainflow:{spec}: {item!r}: expected KEY=VALUE with KEY one of {', '.join(PARAMS)}")
        params[k] = v
    if not board:
        raise ValueError(f"brainflow:{spec}: no board name (e.g. brainflow:synthetic)")
    return board, params


def board_id(name: str) -> int:
    from brainflow.board_shim import BoardIds

    if name.lstrip("-").isdigit():
        return int(name)
    key = name.upper().replace("-", "_")
    for candidate in (key, key + "_BOARD"):
        if candidate in BoardIds.__members__:
            return int(BoardIds[candidate].value)
    raise ValueError(f"brainflow:{name}: not a BrainFlow board (e.g. synthetic, cyton, ganglion, mindrove_wifi)")


class BrainFlowSource(Source):
    kind = "brainflow"
    live = True

    def __init__(self, spec: str):
        try:
            from brainflow.board_shim import BoardShim, BrainFlowError, BrainFlowInputParams
        except ImportError as e:  # pragma: no cover - brainflow is a dependency
            raise LoadError(f"brainflow source: brainflow is not installed ({e})") from None
        name, params = parse_spec(spec)
        self.board_id = board_id(name)
        p = BrainFlowInputParams()
        for k, v in params.items():
            setattr(p, k, int(v) if k in INT_PARAMS else v)
        BoardShim.disable_board_logger()
        try:
            desc = BoardShim.get_board_descr(self.board_id)
            self.emg = list(BoardShim.get_emg_channels(self.board_id))
            self.fs = float(BoardShim.get_sampling_rate(self.board_id))
            self.ts_col = BoardShim.get_timestamp_channel(self.board_id)
            self.accel = list(desc.get("accel_channels", []))
            self.gyro = list(desc.get("gyro_channels", []))
            self.board = BoardShim(self.board_id, p)
            self.board.prepare_session()
            self.board.start_stream(45000)
        except BrainFlowError as e:
            raise LoadError(f"brainflow:{spec}: {e}") from None
        self.spec, self.board_name = spec, desc.get("name", name)
        self.n_channels = len(self.emg)
        if not self.n_channels:
            raise LoadError(f"brainflow:{spec}: board {self.board_name} has no EMG channels")
        self.class_names: tuple[str, ...] = ()
        self.warnings: list[str] = []

    def describe(self) -> dict:
        return {"board": self.board_name, "board_id": self.board_id, "emg_channels": self.emg,
                "accel_channels": self.accel, "gyro_channels": self.gyro}

    def close(self) -> None:
        try:
            self.board.stop_stream()
            self.board.release_session()
        except Exception:  # already released, or the board went away
            pass

    def blocks(self) -> Iterator[Block]:
        empty = np.zeros((0, self.n_channels), dtype=np.float32)
        try:
            while True:
                data = self.board.get_board_data()
                if data.shape[1] == 0:
                    time.sleep(POLL_S)
                    yield Block(empty)
                    continue
                x = data[self.emg].T.astype(np.float32)
                ts = data[self.ts_col]
                imu = []
                if len(self.accel) >= 3:
                    # one IMU reading per block (its last sample): the sleeve's IMU runs at about 100 Hz
                    angles = accel_angles(data[self.accel[:3], -1:].T)[0]
                    imu = [(len(x) - 1, tuple(map(float, angles)), (0.0, 0.0, 0.0))]
                yield Block(x, -1, imu, t_ns=int(round(float(ts[0]) * 1e9)))
        finally:
            self.close()
