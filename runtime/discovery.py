"""Who is alive and what they say: liveliness tokens plus status queries."""

from __future__ import annotations

import json
from typing import Any

import zenoh

from protocol.keys import Keys


def alive_agents(session: zenoh.Session, keys: Keys, timeout: float = 1.0) -> list[tuple[str, str]]:
    found = []
    for reply in session.liveliness().get(keys.all_alive(), timeout=timeout):
        if reply.ok is not None:
            parsed = keys.parse_alive(str(reply.ok.key_expr))
            if parsed:
                found.append(parsed)
    return sorted(set(found))


def query_status(session: zenoh.Session, keys: Keys, kind: str, aid: str,
                 timeout: float = 1.0) -> dict[str, Any] | None:
    """One agent's status reply, or None when it does not answer in time."""
    for reply in session.get(keys.status(kind, aid), timeout=timeout):
        if reply.ok is not None:
            try:
                return json.loads(reply.ok.payload.to_string())
            except (ValueError, UnicodeDecodeError):
                return {"kind": kind, "id": aid, "state": "bad status reply"}
    return None


def all_statuses(session: zenoh.Session, keys: Keys, timeout: float = 1.0) -> dict[tuple[str, str], dict]:
    """Every status reply to one wildcard query, keyed by (kind, id)."""
    out = {}
    for reply in session.get(keys.all_status(), timeout=timeout):
        if reply.ok is None:
            continue
        try:
            st = json.loads(reply.ok.payload.to_string())
            out[(st["kind"], st["id"])] = st
        except (ValueError, KeyError, TypeError, UnicodeDecodeError):
            continue
    return out
