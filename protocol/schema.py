"""Field specs: how one message field is checked on decode.

Each spec turns a decoded msgpack value into the Python value of the field or
raises ProtocolError naming the field. Kept tiny on purpose: the protocol is
small and its checks must be readable next to the message definitions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np


class ProtocolError(ValueError):
    """A payload that does not decode, or decodes to values out of range."""


@dataclass(frozen=True)
class Int:
    lo: int = -(2**63)
    hi: int = 2**64 - 1

    def check(self, name: str, v: Any) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ProtocolError(f"{name}: expected an integer, got {type(v).__name__}")
        if not self.lo <= v <= self.hi:
            raise ProtocolError(f"{name}: {v} out of range [{self.lo}, {self.hi}]")
        return v


@dataclass(frozen=True)
class Float:
    lo: float = -math.inf
    hi: float = math.inf

    def check(self, name: str, v: Any) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ProtocolError(f"{name}: expected a number, got {type(v).__name__}")
        v = float(v)
        if not math.isfinite(v):
            raise ProtocolError(f"{name}: {v} is not finite")
        if not self.lo <= v <= self.hi:
            raise ProtocolError(f"{name}: {v} out of range [{self.lo}, {self.hi}]")
        return v


@dataclass(frozen=True)
class Bool:
    def check(self, name: str, v: Any) -> bool:
        if not isinstance(v, bool):
            raise ProtocolError(f"{name}: expected true or false, got {type(v).__name__}")
        return v


@dataclass(frozen=True)
class Str:
    choices: tuple[str, ...] = ()
    max_len: int = 256

    def check(self, name: str, v: Any) -> str:
        if not isinstance(v, str):
            raise ProtocolError(f"{name}: expected a string, got {type(v).__name__}")
        if len(v) > self.max_len:
            raise ProtocolError(f"{name}: longer than {self.max_len} characters")
        if self.choices and v not in self.choices:
            raise ProtocolError(f"{name}: {v!r} is not one of {', '.join(self.choices)}")
        return v


@dataclass(frozen=True)
class Vec:
    """A fixed-length list of finite floats, each within [lo, hi] (per element if tuples)."""

    n: int
    lo: float | tuple[float, ...] = -math.inf
    hi: float | tuple[float, ...] = math.inf

    def check(self, name: str, v: Any) -> tuple[float, ...]:
        if not isinstance(v, (list, tuple)):
            raise ProtocolError(f"{name}: expected a list of {self.n} numbers, got {type(v).__name__}")
        if len(v) != self.n:
            raise ProtocolError(f"{name}: expected {self.n} numbers, got {len(v)}")
        out = []
        for i, x in enumerate(v):
            lo = self.lo[i] if isinstance(self.lo, tuple) else self.lo
            hi = self.hi[i] if isinstance(self.hi, tuple) else self.hi
            out.append(Float(lo, hi).check(f"{name}[{i}]", x))
        return tuple(out)


@dataclass(frozen=True)
class FloatList:
    max_len: int = 64
    lo: float = -math.inf
    hi: float = math.inf

    def check(self, name: str, v: Any) -> tuple[float, ...]:
        if not isinstance(v, (list, tuple)):
            raise ProtocolError(f"{name}: expected a list of numbers, got {type(v).__name__}")
        if len(v) > self.max_len:
            raise ProtocolError(f"{name}: more than {self.max_len} numbers")
        return tuple(Float(self.lo, self.hi).check(f"{name}[{i}]", x) for i, x in enumerate(v))


SCALAR_TYPES = (bool, int, float, str)


@dataclass(frozen=True)
class Map:
    """A str-keyed map of scalars, lists of numbers or (one level of) nested maps."""

    max_items: int = 64
    nested: bool = True

    def check(self, name: str, v: Any) -> dict[str, Any]:
        if not isinstance(v, dict):
            raise ProtocolError(f"{name}: expected a map, got {type(v).__name__}")
        if len(v) > self.max_items:
            raise ProtocolError(f"{name}: more than {self.max_items} entries")
        out: dict[str, Any] = {}
        for k, x in v.items():
            if not isinstance(k, str):
                raise ProtocolError(f"{name}: key {k!r} is not a string")
            out[k] = self._value(f"{name}.{k}", x)
        return out

    def _value(self, name: str, x: Any) -> Any:
        if isinstance(x, float) and not math.isfinite(x):
            raise ProtocolError(f"{name}: {x} is not finite")
        if isinstance(x, SCALAR_TYPES) or x is None:
            return Str(max_len=4096).check(name, x) if isinstance(x, str) else x
        if isinstance(x, (list, tuple)):
            if all(isinstance(e, str) for e in x) and len(x) <= self.max_items:
                return tuple(x)
            if x and all(isinstance(e, (list, tuple)) for e in x) and len(x) <= 1024:  # points
                return tuple(FloatList(max_len=64).check(f"{name}[{i}]", e) for i, e in enumerate(x))
            return FloatList(max_len=1024).check(name, x)
        if isinstance(x, dict) and self.nested:
            return Map(self.max_items, nested=False).check(name, x)
        raise ProtocolError(f"{name}: unsupported value of type {type(x).__name__}")


@dataclass(frozen=True)
class Struct:
    """A list of small maps with fixed fields (e.g. perceived objects)."""

    fields: dict[str, Any]
    max_len: int = 256

    def check(self, name: str, v: Any) -> tuple[dict[str, Any], ...]:
        if not isinstance(v, (list, tuple)):
            raise ProtocolError(f"{name}: expected a list, got {type(v).__name__}")
        if len(v) > self.max_len:
            raise ProtocolError(f"{name}: more than {self.max_len} entries")
        out = []
        for i, item in enumerate(v):
            if not isinstance(item, dict):
                raise ProtocolError(f"{name}[{i}]: expected a map, got {type(item).__name__}")
            missing = set(self.fields) - set(item)
            if missing:
                raise ProtocolError(f"{name}[{i}]: missing {', '.join(sorted(missing))}")
            out.append({k: spec.check(f"{name}[{i}].{k}", item[k]) for k, spec in self.fields.items()})
        return tuple(out)


ARRAY_DTYPES = ("<f4", "<f8", "|i1", "<i2", "<i4", "|u1", "<u2")


@dataclass(frozen=True)
class Array:
    """A numpy array carried as typed binary: {dtype, shape, data}, never a list of floats."""

    ndim: int = 2
    max_elems: int = 1 << 22
    finite: bool = True

    def check(self, name: str, v: Any) -> np.ndarray:
        if isinstance(v, np.ndarray):
            arr = v
        else:
            if not isinstance(v, dict) or set(v) != {"dtype", "shape", "data"}:
                raise ProtocolError(f"{name}: expected an array map with dtype, shape and data")
            dtype, shape, data = v["dtype"], v["shape"], v["data"]
            if dtype not in ARRAY_DTYPES:
                raise ProtocolError(f"{name}.dtype: {dtype!r} is not one of {', '.join(ARRAY_DTYPES)}")
            if not isinstance(shape, (list, tuple)) or not all(
                isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in shape
            ):
                raise ProtocolError(f"{name}.shape: expected a list of non-negative integers")
            if not isinstance(data, (bytes, bytearray)):
                raise ProtocolError(f"{name}.data: expected bytes, got {type(data).__name__}")
            n = int(np.prod(shape)) if shape else 1
            if n > self.max_elems:
                raise ProtocolError(f"{name}.shape: {n} elements is more than {self.max_elems}")
            dt = np.dtype(dtype)
            if len(data) != n * dt.itemsize:
                raise ProtocolError(f"{name}.data: {len(data)} bytes do not match shape {list(shape)} of {dtype}")
            arr = np.frombuffer(bytes(data), dtype=dt).reshape(shape)
        if arr.ndim != self.ndim:
            raise ProtocolError(f"{name}.shape: expected {self.ndim} dimensions, got {arr.ndim}")
        if self.finite and arr.dtype.kind == "f" and not np.isfinite(arr).all():
            raise ProtocolError(f"{name}: contains NaN or infinite values")
        return arr


def encode_array(arr: np.ndarray) -> dict[str, Any]:
    arr = np.ascontiguousarray(arr)
    dtype = arr.dtype.newbyteorder("<") if arr.dtype.byteorder == ">" else arr.dtype
    arr = arr.astype(dtype, copy=False)
    return {"dtype": dtype.str, "shape": list(arr.shape), "data": arr.tobytes()}


@dataclass(frozen=True)
class Optional:
    inner: Any
    default: Any = None

    def check(self, name: str, v: Any) -> Any:
        return self.default if v is None else self.inner.check(name, v)


def spec(s: Any, default: Any = None, **kw: Any) -> Any:
    """A dataclass field carrying its wire spec."""
    if default is None and "default_factory" not in kw:
        return field(metadata={"spec": s}, **kw)
    if "default_factory" in kw:
        return field(metadata={"spec": s}, **kw)
    return field(default=default, metadata={"spec": s})
