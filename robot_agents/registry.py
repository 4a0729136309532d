"""Robot kinds the `sleevelink robot <kind>` command and the bench know.

Each entry names a RobotCore subclass as "module:Class" (imported only when
that kind runs). Add a kind by adding one line.
"""

from __future__ import annotations

import importlib

KINDS: dict[str, str] = {
    "rover": "robot_agents.rover:RoverCore",
    "arm": "robot_agents.arm:ArmCore",
    "hand": "robot_agents.hand:HandCore",
}


def core_class(kind: str):
    if kind not in KINDS:
        raise ValueError(f"unknown robot kind {kind!r}; choose from {', '.join(KINDS)}")
    module, name = KINDS[kind].split(":")
    return getattr(importlib.import_module(module), name)
