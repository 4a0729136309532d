"""Capabilities: the commands a robot kind accepts, as data every service can read.

A robot kind declares each command it accepts once (robot_agents/registry.py
collects them): its command type (``ctype``, the autonomy level: VJ, MM, SP,
PG, FSM, STOP or a new one such as TRAJ), its name, the arguments it takes
(:class:`Arg`: a typed shape with a range) and whether it is continuous (a
stream the deadman watches). A robot advertises its table in its status JSON;
the interpreter checks command sets against the table of each robot they name;
the robot checks every command it receives against it.

The same table reads and writes as plain JSON / YAML::

    kind: drone
    commands:
      - {type: TRAJ, name: follow, continuous: false,
         args: {waypoints: {type: points, size: 3, min: -50, max: 50, max_len: 32},
                speed: {type: number, min: 0.1, max: 5, required: false}}}
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from .keys import check_id
from .schema import ProtocolError

# A command type is a short upper-case token: an open set (a new kind may bring its own).
_CTYPE_RE = re.compile(r"^[A-Z][A-Z0-9_]{0,15}$")
STOP = ("STOP", "stop")  # every robot honours it, even under e-stop (robot_agents/base.py)


def check_ctype(value: str) -> str:
    if not isinstance(value, str) or not _CTYPE_RE.match(value):
        raise ValueError(f"command type {value!r} must be 1-16 upper-case letters, digits or '_', "
                         "starting with a letter")
    return value


def _num(name: str, v: Any, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ProtocolError(f"{name}: expected a finite number, got {v!r}")
    if not lo <= v <= hi:
        raise ProtocolError(f"{name}: {v} out of range [{lo:g}, {hi:g}]")
    return float(v)


def _vector(name: str, v: Any, size: int, lo: float, hi: float) -> tuple[float, ...]:
    if not isinstance(v, (list, tuple)) or len(v) != size:
        raise ProtocolError(f"{name}: expected a list of {size} numbers, got {v!r}")
    return tuple(_num(f"{name}[{i}]", x, lo, hi) for i, x in enumerate(v))


def _number(a: Arg, name: str, v: Any) -> float:
    return _num(name, v, a.min, a.max)


def _integer(a: Arg, name: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ProtocolError(f"{name}: expected an integer, got {v!r}")
    _num(name, v, a.min, a.max)
    return v


def _bool(_a: Arg, name: str, v: Any) -> bool:
    if not isinstance(v, bool):
        raise ProtocolError(f"{name}: expected true or false, got {v!r}")
    return v


def _string(a: Arg, name: str, v: Any) -> str:
    if not isinstance(v, str) or len(v) > a.max_len:
        raise ProtocolError(f"{name}: expected a string of at most {a.max_len} characters, got {v!r}")
    if a.choices and v not in a.choices:
        raise ProtocolError(f"{name}: {v!r} is not one of {', '.join(a.choices)}")
    return v


def _vec(a: Arg, name: str, v: Any) -> tuple[float, ...]:
    return _vector(name, v, a.size, a.min, a.max)


def _points(a: Arg, name: str, v: Any) -> tuple[tuple[float, ...], ...]:
    if not isinstance(v, (list, tuple)) or not 1 <= len(v) <= a.max_len:
        raise ProtocolError(f"{name}: expected a list of 1..{a.max_len} points, got {v!r}")
    return tuple(_vector(f"{name}[{i}]", p, a.size, a.min, a.max) for i, p in enumerate(v))


# Argument type -> how a value of it is checked (and normalised: lists become tuples).
ARG_TYPES = {"number": _number, "integer": _integer, "bool": _bool, "string": _string,
             "vector": _vec, "points": _points}


@dataclass(frozen=True)
class Arg:
    """One argument: ``type`` is a key of ARG_TYPES; ``size`` for vector / points (a point's
    length), ``max_len`` for strings and points, ``choices`` for strings."""

    type: str
    min: float = -math.inf
    max: float = math.inf
    size: int = 0
    max_len: int = 64
    choices: tuple[str, ...] = ()
    required: bool = True
    doc: str = ""

    def __post_init__(self) -> None:
        if self.type not in ARG_TYPES:
            raise ValueError(f"type {self.type!r} is not one of {', '.join(ARG_TYPES)}")
        if self.type in ("vector", "points") and not 1 <= self.size <= 64:
            raise ValueError(f"a {self.type} needs a size in 1..64, got {self.size}")
        if not self.min <= self.max:
            raise ValueError(f"min {self.min} is above max {self.max}")

    def check(self, name: str, v: Any) -> Any:
        return ARG_TYPES[self.type](self, name, v)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": self.type}
        for k, default in (("min", -math.inf), ("max", math.inf)):
            if getattr(self, k) != default:
                out[k] = getattr(self, k)
        if self.type in ("vector", "points"):
            out["size"] = self.size
        if self.type in ("string", "points"):
            out["max_len"] = self.max_len
        if self.choices:
            out["choices"] = list(self.choices)
        if not self.required:
            out["required"] = False
        if self.doc:
            out["doc"] = self.doc
        return out


def number(lo: float = -math.inf, hi: float = math.inf, **kw: Any) -> Arg:
    return Arg("number", lo, hi, **kw)


def vector(size: int, lo: float = -math.inf, hi: float = math.inf, **kw: Any) -> Arg:
    return Arg("vector", lo, hi, size=size, **kw)


def string(*choices: str, max_len: int = 64, **kw: Any) -> Arg:
    return Arg("string", choices=tuple(choices), max_len=max_len, **kw)


def flag(**kw: Any) -> Arg:
    return Arg("bool", **kw)


def points(size: int, lo: float = -math.inf, hi: float = math.inf, max_len: int = 64, **kw: Any) -> Arg:
    return Arg("points", lo, hi, size=size, max_len=max_len, **kw)


# Args the robot's command gate reads, not the command's handler: confirmation before
# autonomy (robot_agents/pending.py holds the command until a CTL confirm).
GATE_ARGS = {
    "confirm": string("pending", doc="hold the command until CTL confirm"),
    "confirm_timeout_ms": number(1.0, 600_000.0, doc="drop it if no confirm comes within this"),
}


@dataclass(frozen=True)
class Command:
    """One command a kind accepts: (ctype, name), its arguments, continuous or not."""

    ctype: str
    name: str
    args: dict[str, Arg] = field(default_factory=dict)
    continuous: bool = False
    doc: str = ""

    def __post_init__(self) -> None:
        check_ctype(self.ctype)
        check_id(self.name, "command name")

    @property
    def key(self) -> tuple[str, str]:
        return (self.ctype, self.name)

    def label(self) -> str:
        return f"{self.ctype} {self.name}"

    def check_args(self, args: dict[str, Any], where: str = "args") -> dict[str, Any]:
        """The arguments checked and normalised; ProtocolError names the first bad one.
        The command gate's own args (GATE_ARGS) may ride on any command that is not continuous."""
        gate = {} if self.continuous else {k: a.check(f"{where}.{k}", args[k]) for k, a in GATE_ARGS.items()
                                           if k in args}
        args = {k: v for k, v in args.items() if k not in gate}
        unknown = sorted(set(args) - set(self.args))
        if unknown:
            raise ProtocolError(f"{where}.{unknown[0]}: {self.label()} takes no such argument "
                                f"(it takes {', '.join(self.args) or 'none'})")
        out = {}
        for name, a in self.args.items():
            if name in args:
                out[name] = a.check(f"{where}.{name}", args[name])
            elif a.required:
                raise ProtocolError(f"{where}.{name}: missing for {self.label()}")
        return {**out, **gate}

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": self.ctype, "name": self.name, "continuous": self.continuous,
                               "args": {k: a.to_json() for k, a in self.args.items()}}
        if self.doc:
            out["doc"] = self.doc
        return out


@dataclass(frozen=True)
class Capabilities:
    """A robot kind's table: every command it accepts, keyed by (ctype, name)."""

    kind: str
    commands: dict[tuple[str, str], Command] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_id(self.kind, "robot kind")

    @classmethod
    def of(cls, kind: str, commands: Iterable[Command]) -> Capabilities:
        table: dict[tuple[str, str], Command] = {}
        for c in commands:
            if c.key in table:
                raise ValueError(f"robot kind {kind}: {c.label()} declared twice")
            table[c.key] = c
        return cls(kind, table)

    def __contains__(self, key: tuple[str, str]) -> bool:
        return key in self.commands

    def get(self, ctype: str, name: str) -> Command | None:
        return self.commands.get((ctype, name))

    def names(self, ctype: str) -> tuple[str, ...]:
        return tuple(n for t, n in self.commands if t == ctype)

    def summary(self) -> str:
        return ", ".join(c.label() for c in self.commands.values())

    def command(self, ctype: str, name: str) -> Command:
        """The declared command, or ProtocolError saying what this kind takes instead."""
        c = self.commands.get((ctype, name))
        if c is None:
            raise ProtocolError(f"a {self.kind} takes no {ctype} {name} command "
                                f"(it takes {self.summary()})")
        return c

    def check(self, ctype: str, name: str, args: dict[str, Any], where: str = "args") -> dict[str, Any]:
        return self.command(ctype, name).check_args(args, where)

    def to_json(self) -> dict[str, Any]:
        return {"kind": self.kind, "commands": [c.to_json() for c in self.commands.values()]}


def from_json(data: Any, where: str = "capabilities") -> Capabilities:
    """A table from its JSON / YAML form (a status reply, a file); ValueError names the field."""
    def fail(field_: str, problem: str) -> ValueError:
        return ValueError(f"{where}.{field_}: {problem}" if field_ else f"{where}: {problem}")

    if not isinstance(data, dict) or set(data) - {"kind", "commands"}:
        raise fail("", "expected a mapping with kind and commands")
    try:
        kind = check_id(data.get("kind"), "robot kind")
    except ValueError as e:
        raise fail("kind", str(e)) from None
    cmds = data.get("commands")
    if not isinstance(cmds, list):
        raise fail("commands", "expected a list")
    out = []
    for i, c in enumerate(cmds):
        at = f"commands[{i}]"
        if not isinstance(c, dict) or set(c) - {"type", "name", "continuous", "args", "doc"}:
            raise fail(at, "expected a mapping of type, name, continuous, args, doc")
        args = c.get("args") or {}
        if not isinstance(args, dict):
            raise fail(f"{at}.args", "expected a mapping of argument name -> spec")
        try:
            specs = {str(k): _arg(v) for k, v in args.items()}
            cont = c.get("continuous", False)
            if not isinstance(cont, bool):
                raise ValueError(f"continuous: expected true or false, got {cont!r}")
            out.append(Command(c.get("type"), c.get("name"), specs, cont, str(c.get("doc", ""))))
        except (TypeError, ValueError) as e:
            raise fail(at, str(e)) from None
    try:
        return Capabilities.of(kind, out)
    except ValueError as e:
        raise fail("commands", str(e)) from None


_ARG_FIELDS = {"type", "min", "max", "size", "max_len", "choices", "required", "doc"}


def _arg(v: Any) -> Arg:
    if not isinstance(v, dict) or "type" not in v or set(v) - _ARG_FIELDS:
        raise ValueError(f"an argument spec is a mapping of {', '.join(sorted(_ARG_FIELDS))} "
                         f"with a type, got {v!r}")
    kw = dict(v)
    if "choices" in kw:
        kw["choices"] = tuple(kw["choices"])
    for k in ("min", "max"):
        if k in kw and (isinstance(kw[k], bool) or not isinstance(kw[k], (int, float))):
            raise ValueError(f"{k}: expected a number, got {kw[k]!r}")
    return Arg(**kw)
