"""`sleevelink foxglove [--port 8765] [--host 127.0.0.1]`: live traffic in the Foxglove app.

Subscribes to the deployment's namespace over Zenoh and serves every message
over Foxglove's WebSocket protocol (foxglove-sdk's server; open Foxglove and
connect to ``ws://HOST:PORT``), with the same json channels and well-known
schemas as ``sleevelink record export --format foxglove`` (fleet/foxglove.py).
A channel is advertised when its first message arrives.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import foxglove
import zenoh

from runtime.service import open_agent
from runtime.session import add_zenoh_args

from .foxglove import Converter

FIFO = 1 << 16


class Bridge:
    def __init__(self, conv: Converter):
        self.conv = conv
        self.channels: dict[tuple[str, str], foxglove.Channel] = {}
        self.logged = 0

    def feed(self, topic: str, payload: bytes, log_ns: int) -> None:
        for t, schema_name, schema, msg in self.conv.convert(topic, payload, log_ns):
            ch = self.channels.get((t, schema_name))
            if ch is None:
                ch = self.channels[(t, schema_name)] = foxglove.Channel(
                    t, message_encoding="json",
                    schema=foxglove.Schema(name=schema_name, encoding="jsonschema", data=json.dumps(schema).encode()))
            ch.log(json.dumps(msg, separators=(",", ":")).encode(), log_time=log_ns)
            self.logged += 1


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sleevelink foxglove", description=__doc__.splitlines()[0])
    p.add_argument("--port", type=int, default=8765, help="WebSocket port (default 8765)")
    p.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1)")
    p.add_argument("--id", default="foxglove", help="agent id")
    p.add_argument("--log-level", default=None)
    add_zenoh_args(p)
    return p


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    if not 0 < args.port < 65536:
        print(f"sleevelink foxglove: --port {args.port}: not a port", file=sys.stderr)
        return 2
    try:
        server = foxglove.start_server(name="sleevelink", host=args.host, port=args.port)
    except Exception as e:  # the SDK raises a RuntimeError-like error when the port is taken
        print(f"sleevelink foxglove: cannot serve on {args.host}:{args.port}: {e}", file=sys.stderr)
        return 2
    agent = open_agent("viz", args)
    bridge = Bridge(Converter(agent.keys))
    sub = agent.session.declare_subscriber(agent.keys.all(), zenoh.handlers.FifoChannel(FIFO))
    agent.install_signal_handlers()
    agent.state = "serving"
    agent.status_extra = lambda: {"foxglove_url": f"ws://{args.host}:{server.port}", "logged": bridge.logged,
                                  "channels": len(bridge.channels), "skipped": bridge.conv.skipped}
    print(f"sleevelink foxglove: serving ws://{args.host}:{server.port} (Foxglove: open connection)",
          file=sys.stderr)
    try:
        while not agent.stopping:
            s = sub.try_recv()
            if s is None:
                time.sleep(0.005)
                continue
            data = s.payload.to_bytes()
            if data:
                with agent.lock:
                    bridge.feed(str(s.key_expr), data, time.time_ns())
    finally:
        sub.undeclare()
        server.stop()
        agent.close()
    return 0
