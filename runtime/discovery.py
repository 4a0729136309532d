"""Who is alive and what they say: liveliness tokens plus status queries."""

from __future__ import annotations

import json
import time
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


def wait_alive(session: zenoh.Session, keys: Keys, expected: set[tuple[str, str]],
               timeout: float) -> set[tuple[str, str]]:
    """Poll liveliness until every (kind, id) in ``expected`` is up; what is still missing
    after ``timeout`` seconds (empty when all came up)."""
    deadline = time.monotonic() + timeout
    while True:
        missing = expected - set(alive_agents(session, keys))
        if not missing or time.monotonic() >= deadline:
            return missing
        time.sleep(0.5)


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
