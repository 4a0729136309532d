"""YAML read with line numbers, so a config error names its file, line and field.

``load_yaml`` returns a :class:`Node` tree; every accessor checks a type or a
range and raises :class:`ConfigError` as ``file:line: field: problem``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

from protocol.yamlfile import YamlFileError, read_yaml


class ConfigError(ValueError):
    """A command-set file that cannot be used; the message names file, line and field."""


class _LineLoader(yaml.SafeLoader):
    """SafeLoader that keeps each value's line (1-based) next to it."""


def _construct_mapping(loader: _LineLoader, node: yaml.MappingNode) -> dict:
    loader.flatten_mapping(node)
    out: dict[Any, Any] = {}
    for knode, vnode in node.value:
        key = loader.construct_object(knode, deep=True)
        if key in out:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", knode.start_mark)
        out[key] = (loader.construct_object(vnode, deep=True), vnode.start_mark.line + 1)
    return _Lined(out, node.start_mark.line + 1)


def _construct_sequence(loader: _LineLoader, node: yaml.SequenceNode) -> list:
    return _Lined([(loader.construct_object(v, deep=True), v.start_mark.line + 1) for v in node.value],
                  node.start_mark.line + 1)


class _Lined:
    """A mapping or list whose items are (value, line) pairs."""

    def __init__(self, items: Any, line: int):
        self.items = items
        self.line = line


_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)


class Node:
    """One value of the file with where it came from (file, line, dotted field path)."""

    def __init__(self, raw: Any, file: str, line: int, field: str):
        self.raw = raw
        self.file = file
        self.line = line
        self.field = field

    def error(self, problem: str) -> ConfigError:
        where = f"{self.file}:{self.line}"
        return ConfigError(f"{where}: {self.field}: {problem}" if self.field else f"{where}: {problem}")

    # -- containers ---------------------------------------------------------
    def is_map(self) -> bool:
        return isinstance(self.raw, _Lined) and isinstance(self.raw.items, dict)

    def mapping(self, allowed: tuple[str, ...] | None = None) -> Node:
        if not self.is_map():
            raise self.error(f"expected a mapping, got {_kind(self.raw)}")
        if allowed is not None:
            for k in self.raw.items:
                if k not in allowed:
                    raise self.child(k).error(f"unknown field (expected one of {', '.join(allowed)})")
        return self

    def keys(self) -> list[str]:
        return [str(k) for k in self.mapping().raw.items]

    def has(self, key: str) -> bool:
        return key in self.mapping().raw.items

    def child(self, key: str) -> Node:
        value, line = self.raw.items[key]
        return Node(value, self.file, line, f"{self.field}.{key}" if self.field else str(key))

    def req(self, key: str) -> Node:
        if not self.has(key):
            raise self.error(f"missing field {key!r}")
        return self.child(key)

    def opt(self, key: str) -> Node | None:
        return self.child(key) if self.has(key) and self.raw.items[key][0] is not None else None

    def items(self) -> list[tuple[str, Node]]:
        return [(str(k), self.child(k)) for k in self.mapping().raw.items]

    def seq(self) -> list[Node]:
        if not (isinstance(self.raw, _Lined) and isinstance(self.raw.items, list)):
            raise self.error(f"expected a list, got {_kind(self.raw)}")
        return [Node(v, self.file, line, f"{self.field}[{i}]") for i, (v, line) in enumerate(self.raw.items)]

    # -- scalars ------------------------------------------------------------
    def number(self, lo: float = -math.inf, hi: float = math.inf) -> float:
        v = self.raw
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(f"expected a number, got {_kind(v)}")
        if not math.isfinite(v) or not lo <= v <= hi:
            raise self.error(f"{v} is out of range [{lo}, {hi}]")
        return float(v)

    def integer(self, lo: int, hi: int) -> int:
        v = self.raw
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(f"expected an integer, got {_kind(v)}")
        if not lo <= v <= hi:
            raise self.error(f"{v} is out of range [{lo}, {hi}]")
        return v

    def boolean(self) -> bool:
        if not isinstance(self.raw, bool):
            raise self.error(f"expected true or false, got {_kind(self.raw)}")
        return self.raw

    def string(self, choices: tuple[str, ...] = ()) -> str:
        if not isinstance(self.raw, str) or not self.raw:
            raise self.error(f"expected a non-empty string, got {_kind(self.raw)}")
        if choices and self.raw not in choices:
            raise self.error(f"{self.raw!r} is not one of {', '.join(choices)}")
        return self.raw

    def vec(self, n: int, lo: float = -math.inf, hi: float = math.inf) -> tuple[float, ...]:
        items = self.seq()
        if len(items) != n:
            raise self.error(f"expected {n} numbers, got {len(items)}")
        return tuple(item.number(lo, hi) for item in items)

    def plain(self) -> Any:
        """The value with line bookkeeping removed (for free-form args)."""
        return _plain(self.raw)


def _plain(v: Any) -> Any:
    if isinstance(v, _Lined):
        if isinstance(v.items, dict):
            return {k: _plain(x) for k, (x, _line) in v.items.items()}
        return [_plain(x) for x, _line in v.items]
    return v


def _kind(v: Any) -> str:
    if isinstance(v, _Lined):
        return "a mapping" if isinstance(v.items, dict) else "a list"
    return "nothing" if v is None else type(v).__name__


def load_yaml(path: str | Path) -> Node:
    path = Path(path)
    try:
        raw = read_yaml(path, "command sets", loader=_LineLoader)
    except YamlFileError as e:
        raise ConfigError(str(e)) from None
    return Node(raw, str(path), 1, "")
