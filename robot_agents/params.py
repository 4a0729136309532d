"""Typed robot parameters: one frozen dataclass per kind, and the command-line flags made from it.

A field declared with :func:`param` carries its help text, its range and
(optionally) a parser for its flag's text; ``add_params`` turns the fields into
``--flag-name`` options and ``params_from_args`` builds the dataclass back from
the parsed arguments, checking every range (ValueError names the flag). The
cores read ``self.params.max_linear``, never ``getattr(args, ...)``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any


def param(default: Any, help: str, lo: float = -math.inf, hi: float = math.inf, *,
          parse: Callable[[str], Any] | None = None, metavar: str | None = None,
          open_lo: bool = False) -> Any:
    """A parameter field: default, help for its flag, range [lo, hi] (or (lo, hi] with open_lo)."""
    return field(default=default, metadata={"help": help, "lo": lo, "hi": hi, "parse": parse,
                                            "metavar": metavar, "open_lo": open_lo})


@dataclass(frozen=True)
class RobotParams:
    """What every kind takes; a kind's Params subclasses it."""

    deadman_ms: float = param(300.0, "stop when no fresh continuous command came for N ms",
                              0.0, 600_000.0, metavar="N", open_lo=True)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            check_range(f, getattr(self, f.name))


def flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def check_range(f: dataclasses.Field, v: Any) -> None:
    lo, hi = f.metadata.get("lo", -math.inf), f.metadata.get("hi", math.inf)
    if v is None or isinstance(v, (bool, str, tuple)):
        return
    below = v <= lo if f.metadata.get("open_lo") else v < lo
    if below or v > hi:
        left = "(" if f.metadata.get("open_lo") else "["
        raise ValueError(f"{flag(f.name)}: {v:g} must be in {left}{lo:g}, {hi:g}]")


def add_params(parser: argparse.ArgumentParser, cls: type[RobotParams], title: str) -> None:
    """One flag per field (the base RobotParams' fields go into the shell's own group)."""
    group = parser.add_argument_group(title)
    for f in dataclasses.fields(cls):
        m = f.metadata
        target = parser if f.name in _BASE else group
        kind = str if m.get("parse") else (float if isinstance(f.default, float) else
                                  int if isinstance(f.default, int) and not isinstance(f.default, bool) else str)
        default = ("none" if f.default is None else
                   ",".join(f"{v:g}" for v in f.default) if isinstance(f.default, tuple) else f.default)
        target.add_argument(flag(f.name), dest=f.name, type=kind, default=f.default,
                            metavar=m.get("metavar"), help=f"{m.get('help', '')} (default {default})")


def params_from_args(cls: type[RobotParams], args: argparse.Namespace) -> RobotParams:
    """The dataclass from parsed flags; a field's ``parse`` reads its flag's text."""
    kw = {}
    for f in dataclasses.fields(cls):
        v = getattr(args, f.name)
        parse = f.metadata.get("parse")
        kw[f.name] = parse(v) if parse is not None and isinstance(v, str) else v
    return cls(**kw)


_BASE = {f.name for f in dataclasses.fields(RobotParams)}
