"""The one declarative schema layer: field types with their constraints, and errors naming the field.

Messages (protocol.messages) and every YAML file (command sets, worlds, manifests,
operator scripts, scenarios, host manifests) declare their fields once, as msgspec
Structs whose fields are the types below (``Annotated[float, Meta(ge=, le=)]`` etc.).
msgspec checks them while it decodes msgpack or converts a parsed YAML document.
When it refuses, :func:`explain` turns its ValidationError (a path such as
``$.timeline[3].gesture`` and a terse reason) into the field's dotted name and one
readable problem, e.g. ``gesture.confidence: 1.5 out of range [0.0, 1.0]``;
YAML readers put the file and line in front (protocol.yamlfile).
"""

from __future__ import annotations

import math
import re
import sys
import types
import typing
from typing import Annotated, Any, Literal, Union

import msgspec
from msgspec import Meta

MAX_FLOAT = sys.float_info.max  # a bound of +-MAX_FLOAT refuses inf; NaN fails every bound


class ProtocolError(ValueError):
    """A payload that does not decode, or decodes to values out of range."""


# -- field types -------------------------------------------------------------------
def Float(lo: float = -MAX_FLOAT, hi: float = MAX_FLOAT) -> Any:
    """A finite number within [lo, hi]; integers are accepted."""
    return Annotated[float, Meta(ge=lo, le=hi)]


def Int(lo: int = -(2**63), hi: int = 2**63 - 1) -> Any:
    """An integer within [lo, hi] (msgspec bounds are int64)."""
    return Annotated[int, Meta(ge=lo, le=hi)]


def Str(max_len: int = 256, min_len: int = 0) -> Any:
    return Annotated[str, Meta(min_length=min_len, max_length=max_len)]


def Name(max_len: int = 256) -> Any:
    """A non-empty string (a name, an id, a gesture)."""
    return Str(max_len, 1)


def OneOf(choices: tuple[str, ...]) -> Any:
    return Literal[choices]  # type: ignore[valid-type]


def Vec(n: int, lo: float | tuple[float, ...] = -MAX_FLOAT, hi: float | tuple[float, ...] = MAX_FLOAT) -> Any:
    """n finite numbers, each within [lo, hi] (per element if tuples); decodes to a tuple.

    Never put a Vec in a Union with a constrained number: msgspec (0.18 to 0.23 at least)
    crashes the interpreter on ``Union[Annotated[float, Meta(...)], tuple[float, float]]``;
    use ``ListOf(item, n, n)`` there."""
    los = lo if isinstance(lo, tuple) else (lo,) * n
    his = hi if isinstance(hi, tuple) else (hi,) * n
    return tuple[tuple(Float(a, b) for a, b in zip(los, his))]  # type: ignore[misc]


def FloatList(max_len: int = 64, lo: float = -MAX_FLOAT, hi: float = MAX_FLOAT) -> Any:
    return Annotated[tuple[Float(lo, hi), ...], Meta(max_length=max_len)]


def ListOf(item: Any, max_len: int = 1024, min_len: int = 0) -> Any:
    return Annotated[list[item], Meta(min_length=min_len, max_length=max_len)]


# lists hold numbers, strings or lists of numbers (points: a trajectory's waypoints)
_SCALAR = Union[None, bool, int, Float(), Str(4096), list[Str(4096) | Float() | ListOf(Float(), 64)]]
# A str-keyed map of scalars, lists of numbers or strings, and one level of nested maps.
Map = Annotated[dict[str, _SCALAR | Annotated[dict[str, _SCALAR], Meta(max_length=64)]], Meta(max_length=64)]


def check(name: str, value: Any, type_: Any) -> Any:
    """``value`` converted to ``type_`` (a type above), or ProtocolError naming ``name``."""
    try:
        return msgspec.convert(value, type_)
    except msgspec.ValidationError as e:
        path, problem = explain(e, value, type_)
        raise ProtocolError(f"{dotted([name, *path])}: {problem}") from None


# -- ValidationError -> (path, problem) ----------------------------------------------
_AT = re.compile(r"^(?P<head>.*?)(?: - at `\$(?P<path>[^`]*)`)?$", re.S)
_STEP = re.compile(r"\.([^.\[]+)|\[(\d+|\.\.\.)\]")
_WORDS = {"int": "an integer", "float": "a number", "str": "a string", "bool": "true or false",
          "array": "a list", "object": "a mapping", "null": "nothing", "bytes": "bytes"}
UNKNOWN_KEY = "..."  # msgspec's path step for a map value; explain() finds the key


def explain(err: msgspec.ValidationError, doc: Any, type_: Any) -> tuple[list, str]:
    """Where in ``doc`` (as a path of keys and indices) ``err`` happened, and a one-line problem."""
    m = _AT.match(str(err))
    head = m["head"]
    path: list = [int(i) if i and i.isdigit() else (i or k) for k, i in _STEP.findall(m["path"] or "")]
    path = _name_map_keys(doc, type_, path)
    field = re.match(r"Object (missing required|contains unknown) field `([^`]+)`", head)
    if field:
        tp = _type_at(type_, path)
        path.append(field[2])
        if field[1].startswith("missing"):
            return path, "missing"
        return path, f"unknown field (expected one of {', '.join(_field_names(tp))})"
    value, _found = _value_at(doc, path)
    return path, _problem(head, value, _type_at(type_, path))


def _bound(m: re.Match, value: Any, tp: Any) -> str:
    if m[1] not in ("int", "float"):
        return m.string
    if isinstance(value, float) and not math.isfinite(value):
        return f"{value} is not finite"
    meta = _meta(tp)
    lo = next((x for x in (meta.get("ge"), meta.get("gt")) if x is not None), -math.inf)
    hi = next((x for x in (meta.get("le"), meta.get("lt")) if x is not None), math.inf)
    show = [(-math.inf if lo == -MAX_FLOAT else lo), (math.inf if hi == MAX_FLOAT else hi)]
    left, right = "(" if "gt" in meta else "[", ")" if "lt" in meta else "]"
    return f"{value} out of range {left}{show[0]}, {show[1]}{right}"


def _length(m: re.Match, value: Any, tp: Any) -> str:
    kind, op, n = m[1], m[2], m[3]
    unit = {"str": "characters", "object": "entries"}.get(kind, "items")
    if kind == "str" and op == ">=" and n == "1":
        return "must not be empty"
    if op:
        return f"{'more' if op == '<=' else 'fewer'} than {n} {unit}"
    got = m[4] if m[4] is not None else (len(value) if isinstance(value, (list, str)) else "?")
    return f"expected {n} {unit}, got {got}"


def _typed(m: re.Match, value: Any, tp: Any) -> str:
    words = [_WORDS.get(w.strip(), w.strip()) for w in m[1].split("|")]
    want = " or ".join(words) if len(words) < 3 else f"{', '.join(words[:-1])} or {words[-1]}"
    return f"expected {want}, got {_WORDS.get(m[2], m[2])}"


def _choice(m: re.Match, value: Any, tp: Any) -> str:
    return f"{value!r} is not one of {', '.join(map(str, typing.get_args(_strip(tp))))}"


# msgspec's reason -> our wording; a reason none of these match (a dec_hook's own) is kept
_PROBLEMS = [
    (re.compile(r"Expected `(\w+)` ([<>]=?) "), _bound),
    (re.compile(r"Expected `(\w+)` of length (<=|>=)? ?(\d+)(?:, got (\d+))?"), _length),
    (re.compile(r"Expected `([^`]+)`, got `(\w+)`"), _typed),
    (re.compile(r"Invalid enum value"), _choice),
]


def _problem(head: str, value: Any, tp: Any) -> str:
    tp = _member_for(tp, value)
    for pattern, say in _PROBLEMS:
        m = pattern.match(head)
        if m:
            return say(m, value, tp)
    return head


def dotted(path: list) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _strip(tp: Any) -> Any:
    """The type without Annotated metadata (and Optional's None)."""
    while typing.get_origin(tp) is Annotated:
        tp = typing.get_args(tp)[0]
    if typing.get_origin(tp) in (Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return _strip(args[0])
    return tp


def _member_for(tp: Any, value: Any) -> Any:
    """The member of a union ``tp`` that a value of this kind was checked against."""
    s = _strip(tp)
    if typing.get_origin(s) not in (Union, types.UnionType):
        return tp
    kinds = {bool: (bool,), int: (int, float), float: (float, int), str: (str,)}
    for a in typing.get_args(s):
        base = _strip(a)
        base = typing.get_origin(base) or base
        if isinstance(value, (list, tuple)) and base in (list, tuple):
            return a
        if isinstance(value, dict) and (base is dict or (isinstance(base, type) and issubclass(base, msgspec.Struct))):
            return a
        if base in kinds.get(type(value), ()):
            return a
    return tp


def _meta(tp: Any) -> dict:
    out: dict = {}
    while typing.get_origin(tp) is Annotated:
        tp, *metas = typing.get_args(tp)
        for mt in metas:
            if isinstance(mt, Meta):
                out.update({k: getattr(mt, k) for k in ("ge", "gt", "le", "lt") if getattr(mt, k) is not None})
    return out


def _field_names(tp: Any) -> list[str]:
    tp = _strip(tp)
    if isinstance(tp, type) and issubclass(tp, msgspec.Struct):
        return [f.encode_name for f in msgspec.structs.fields(tp)]
    return []


def _step(tp: Any, key: Any) -> Any:
    """The type of ``tp``'s member ``key`` (a field name, an index or a map key)."""
    tp = _strip(tp)
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if isinstance(tp, type) and issubclass(tp, msgspec.Struct):
        for f in msgspec.structs.fields(tp):
            if f.encode_name == key:
                return f.type
        return Any
    if origin in (Union, types.UnionType):
        want = (list, tuple) if isinstance(key, int) else (dict,)
        for a in args:
            s = _strip(a)
            o = typing.get_origin(s) or s
            if (isinstance(o, type) and issubclass(o, want)) or (
                    isinstance(s, type) and issubclass(s, msgspec.Struct) and not isinstance(key, int)):
                return _step(a, key)
        return Any
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return args[0]
        return args[key] if isinstance(key, int) and key < len(args) else Any
    if origin in (list, set, frozenset):
        return args[0]
    if origin is dict:
        return args[1]
    return Any


def _type_at(tp: Any, path: list) -> Any:
    for key in path:
        tp = _step(tp, key)
    return tp


def _value_at(doc: Any, path: list) -> tuple[Any, bool]:
    for key in path:
        if isinstance(doc, dict) and key in doc:
            doc = doc[key]
        elif isinstance(doc, (list, tuple)) and isinstance(key, int) and key < len(doc):
            doc = doc[key]
        else:
            return None, False
    return doc, True


def _name_map_keys(doc: Any, tp: Any, path: list) -> list:
    """Replace msgspec's ``[...]`` (a map value) with the key whose value fails."""
    out: list = []
    for key in path:
        if key == UNKNOWN_KEY and isinstance(doc, dict):
            value_type = _step(tp, key)
            bad = next((k for k, v in doc.items() if not _fits(v, value_type)), None)
            if bad is None:
                out.append(key)
                return out + path[len(out):]
            key = bad
        out.append(key)
        tp = _step(tp, key)
        doc, _found = _value_at(doc, [key])
    return out


def _fits(value: Any, tp: Any) -> bool:
    try:
        msgspec.convert(value, tp)
    except (msgspec.ValidationError, TypeError):
        return False
    return True
