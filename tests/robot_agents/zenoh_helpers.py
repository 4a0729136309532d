"""What the robot agents' multi-process tests share: a peer session on loopback and status polling."""

from __future__ import annotations

import json
import time

import zenoh

from protocol.keys import Keys

KEYS = Keys()


def open_session(*ports: int) -> zenoh.Session:
    """A peer that joins agents listening on these loopback ports (multicast scouting off)."""
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{p}" for p in ports]))
    conf.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def status(s: zenoh.Session, rid: str, timeout: float = 60.0) -> dict:  # a hang guard
    """The robot's status JSON, asked again until it answers."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for r in s.get(KEYS.status("robot", rid), timeout=1.0):
            if r.ok is not None:
                return json.loads(r.ok.payload.to_bytes())
        time.sleep(0.2)
    raise AssertionError(f"no status from {rid}")
