"""`sleevelink router`: an embedded Zenoh router (zenoh-python in router mode).

For deployments where ``zenohd`` is not installed. It is an agent like any
other (liveliness token, status queryable), so `sleevelink status` lists it.
"""

from __future__ import annotations

from runtime.service import open_agent, service_parser

DEFAULT_LISTEN = "tcp/0.0.0.0:7447"


def main(argv: list[str]) -> int:
    p = service_parser("sleevelink router", "Run an embedded Zenoh router.", default_id="router")
    args = p.parse_args(argv)
    args.mode = "router"
    args.listen = args.listen or [DEFAULT_LISTEN]
    agent = open_agent("router", args)
    agent.status_extra = lambda: {"listen": args.listen, "connect": args.connect or []}
    agent.state = "running"
    return agent.run_forever()
