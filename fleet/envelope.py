"""Read ``seq`` and ``t_ns`` from a message's envelope without building the whole map.

A msgspec decoder for a two-field struct reads the msgpack map by field name,
in any order, and skips the other fields without building them: it depends on
no package's field order. Measured in one run on this shared machine (load
about 9), per 212-byte Feedback: 3.8 us against 15.8 us for the byte search it
replaced and 21.4 us for ``msgpack.unpackb`` of the whole map.
"""

from __future__ import annotations

import msgspec


class _Envelope(msgspec.Struct):
    seq: int | None = None
    t_ns: int | None = None


_decode = msgspec.msgpack.Decoder(_Envelope).decode


def seq_and_time(data: bytes) -> tuple[int, int] | None:
    """(seq, t_ns) of a protocol message, or None when the payload carries neither."""
    try:
        env = _decode(data)
    except (msgspec.DecodeError, msgspec.ValidationError):  # not a msgpack map, or not ints
        return None
    if env.seq is None or env.t_ns is None:
        return None
    return env.seq, env.t_ns
