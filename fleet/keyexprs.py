"""Key expressions given on a command line, checked with one clear error."""

from __future__ import annotations

import zenoh


def key_expr(text: str, flag: str = "--keys") -> zenoh.KeyExpr:
    """A canonical key expression, or ValueError naming the flag and the problem."""
    try:
        return zenoh.KeyExpr.autocanonize(text)
    except zenoh.ZError as e:
        reason = str(e).split(" at /", 1)[0]  # drop the Rust source location
        raise ValueError(f"{flag} {text!r}: not a key expression ({reason})") from None
