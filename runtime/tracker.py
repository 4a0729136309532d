"""What the camera trackers (hand landmarks, skeleton) share: their command line and their pace.

Each reads frames ``(seconds, data)`` from a source and turns them into one arm's commands;
``tracker_parser`` is their common command line (``--source``, ``--robot``, ``--fps``,
``--speed``) and ``paced`` hands the frames over at ``--speed`` times the frames' own clock
(0: as fast as they come), stopping when the agent stops.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Iterable, Iterator
from typing import Any

from .service import service_parser


def tracker_parser(prog: str, description: str, default_id: str, source_help: str,
                   fps_help: str) -> argparse.ArgumentParser:
    p = service_parser(prog, description, default_id=default_id)
    p.add_argument("--source", default="sim", help=source_help)
    p.add_argument("--robot", default="arm1", help="the arm to command")
    p.add_argument("--fps", type=float, default=30.0, help=fps_help)
    p.add_argument("--speed", type=float, default=1.0, help="1 = real time; 0 = as fast as possible")
    return p


def paced(agent, frames: Iterable[tuple[float, Any]], speed: float) -> Iterator[tuple[float, Any]]:
    """The frames, each no earlier than its time after the first (divided by ``speed``)."""
    t_wall0, t_frame0 = time.monotonic(), None
    for t, data in frames:
        if agent.stopping:
            return
        t_frame0 = t if t_frame0 is None else t_frame0
        if speed > 0:
            agent.wait(max(0.0, (t - t_frame0) / speed - (time.monotonic() - t_wall0)))
        yield t, data
