"""What every agent's command line shares: --id, --config, the Zenoh flags, logging."""

from __future__ import annotations

import argparse

from .agent import Agent
from .logs import setup_logging
from .session import ZenohSettings, add_zenoh_args


def service_parser(prog: str, description: str, default_id: str | None = None) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description=description)
    p.add_argument("--id", default=default_id, required=default_id is None, help="agent id (one key chunk)")
    p.add_argument("--config", metavar="FILE", help="service config file (YAML)")
    p.add_argument("--log-level", default=None, help="DEBUG, INFO, WARNING (env SLEEVELINK_LOG)")
    add_zenoh_args(p)
    return p


def open_agent(kind: str, args: argparse.Namespace) -> Agent:
    """Logging, Zenoh settings from flags / env, and an opened agent (liveliness + status)."""
    setup_logging(args.log_level)
    settings = ZenohSettings.from_args(args)
    return Agent(kind, args.id, settings, namespace=args.namespace).open()
