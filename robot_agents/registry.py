"""Robot kinds: which RobotCore class runs each, and so the commands each accepts.

The built-in kinds are named as "module:Class" (imported only when asked for).
Another kind plugs in without editing this package, in one of two ways:

- ``register(DroneCore)`` from Python (then ``robot_agents.shell.run("drone", argv)``
  runs it as an agent, like ``sleevelink robot drone``);
- an installed distribution's entry point in the group ``sleevelink.robot_kinds``
  (``drone = "my_pkg.drone:DroneCore"``), found by ``sleevelink robot drone``.

A kind's capability table is its core class's ``capabilities``, built from its
``@command`` declarations (robot_agents/base.py): the one place it is written.
``sleevelink robot --capabilities`` prints every kind's table; the interpreter
ships that output as its table of the known kinds.
"""

from __future__ import annotations

import importlib
from importlib.metadata import entry_points

from protocol.capabilities import Capabilities
from protocol.keys import check_id

ENTRY_POINT_GROUP = "sleevelink.robot_kinds"
BUILT_IN: dict[str, str] = {
    "rover": "robot_agents.rover:RoverCore",
    "arm": "robot_agents.arm:ArmCore",
    "hand": "robot_agents.hand:HandCore",
}
_registered: dict[str, type] = {}


def register(cls: type, kind: str | None = None) -> type:
    """Add a RobotCore subclass as a robot kind (its ``kind`` unless given); returns it."""
    from .base import RobotCore

    kind = check_id(kind or getattr(cls, "kind", ""), "robot kind")
    if not (isinstance(cls, type) and issubclass(cls, RobotCore)):
        raise TypeError(f"robot kind {kind}: {cls!r} is not a RobotCore subclass")
    if kind != cls.kind:
        raise ValueError(f"robot kind {kind}: {cls.__name__}.kind is {cls.kind!r}")
    if kind in BUILT_IN:
        raise ValueError(f"robot kind {kind} is built in; give the new kind another name")
    _registered[kind] = cls
    return cls


def _plugins() -> dict[str, str]:
    return {ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)}


def kinds() -> tuple[str, ...]:
    """Every kind known now: built in, registered, installed as a plug-in."""
    return tuple(dict.fromkeys([*BUILT_IN, *_registered, *_plugins()]))


def core_class(kind: str) -> type:
    if kind in _registered:
        return _registered[kind]
    target = BUILT_IN.get(kind) or _plugins().get(kind)
    if target is None:
        raise ValueError(f"unknown robot kind {kind!r}; choose from {', '.join(kinds())}")
    module, name = target.split(":")
    cls = getattr(importlib.import_module(module), name)
    if getattr(cls, "kind", None) != kind:
        raise ValueError(f"robot kind {kind}: {target}.kind is {getattr(cls, 'kind', None)!r}")
    return cls


def capabilities(kind: str) -> Capabilities:
    return core_class(kind).capabilities
