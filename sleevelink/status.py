"""`sleevelink status`: every live agent (from liveliness) and its status reply.

An agent that holds a liveliness token but does not answer its status query
within the timeout is shown as "not answering".
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

from protocol.keys import Keys
from runtime.discovery import alive_agents, all_statuses, query_status
from runtime.session import ENV_CONFIG, ENV_CONNECT, SessionError, ZenohSettings, add_zenoh_args

from .fleet_view import fleet_lines, fleet_view

DEFAULT_CONNECT = "tcp/127.0.0.1:7447"
COLUMNS = ("KIND", "ID", "STATE", "HOST", "PID", "UPTIME_S", "IN", "OUT", "DECODE_ERR", "DETAIL")


def collect(session, keys: Keys, timeout: float) -> list[dict]:
    """One row per live agent; statuses come from one wildcard query, stragglers asked one by one."""
    alive = alive_agents(session, keys, timeout)
    statuses = all_statuses(session, keys, timeout)
    rows = []
    for kind, aid in alive:
        st = statuses.get((kind, aid)) or query_status(session, keys, kind, aid, timeout)
        rows.append(st if st is not None else {"kind": kind, "id": aid, "state": "not answering"})
    return rows


def detail(st: dict) -> str:
    """The one thing worth seeing per kind of agent."""
    for field in ("selected_robot", "mode", "source", "file", "model_id", "listen"):
        if st.get(field):
            v = st[field]
            return f"{field}={','.join(v) if isinstance(v, list) else v}"
    return st.get("last_error", "")[:40]


def table(rows: list[dict]) -> str:
    cells = [COLUMNS] + [(
        r.get("kind", ""), r.get("id", ""), r.get("state", ""), r.get("host", ""),
        str(r.get("pid", "")), f"{r['uptime_s']:.1f}" if "uptime_s" in r else "",
        str(sum((r.get("messages_in") or {}).values())) if "messages_in" in r else "",
        str(sum((r.get("messages_out") or {}).values())) if "messages_out" in r else "",
        str(r.get("decode_errors", "")), detail(r),
    ) for r in rows]
    widths = [max(len(str(c[i])) for c in cells) for i in range(len(COLUMNS))]
    return "\n".join("  ".join(str(c[i]).ljust(widths[i]) for i in range(len(COLUMNS))).rstrip()
                     for c in cells)


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="sleevelink status", description=__doc__.splitlines()[0])
    add_zenoh_args(p)
    p.add_argument("--json", action="store_true", help="print the status replies as JSON")
    p.add_argument("--fleet", action="store_true",
                   help="with --json: print the fleet view (groups, selected robots, what is stale) instead")
    p.add_argument("--watch", action="store_true", help="refresh every --interval seconds until Ctrl-C")
    p.add_argument("--interval", type=float, default=1.0)
    p.add_argument("--timeout", type=float, default=1.0, help="seconds to wait for replies")
    args = p.parse_args(argv)
    # a deployment's config file (deploy/render.py) names the router, the mode and the TLS identity
    has_config = bool(args.zenoh_config or os.environ.get(ENV_CONFIG))
    if not args.connect and not os.environ.get(ENV_CONNECT) and not has_config:
        args.connect = [DEFAULT_CONNECT]
    if not has_config:
        args.mode = args.mode or "client"
    settings = ZenohSettings.from_args(args)
    keys = Keys(args.namespace)
    try:
        session = settings.open()
    except SessionError as e:
        print(f"sleevelink status: {e}", file=sys.stderr)
        return 2
    with session:
        while True:
            rows = collect(session, keys, args.timeout)
            view = fleet_view([r for r in rows if r.get("state") != "not answering"],
                              [(r["kind"], r["id"]) for r in rows], time.time())
            if args.json:
                print(json.dumps(view if args.fleet else rows, indent=2, default=str))
            else:
                if args.watch:
                    print("\033[2J\033[H", end="")
                print(table(rows) if rows else f"no agents alive under {keys.namespace}/")
                if rows:
                    print("\n" + "\n".join(fleet_lines(view)))
            if not args.watch:
                return 0
            try:
                time.sleep(args.interval)
            except KeyboardInterrupt:
                return 0
