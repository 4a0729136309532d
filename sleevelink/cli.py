"""`sleevelink` command line: one subcommand per service or tool.

Each subcommand's module owns its own argument parser (``main(argv)``), so a
service's flags live next to its code and are imported only when that
subcommand runs; the top level only knows names and one-line help.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from protocol import __version__
from protocol.schema import ProtocolError
from runtime.session import SessionError

# subcommand -> (module with main(argv), one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "sleeve": ("sleeve_edge.agent", "run a sleeve edge agent (sim, dataset or mcap source)"),
    "calibrate": ("sleeve_edge.calibrate_cli", "calibrate a running sleeve agent over Zenoh"),
    "interpreter": ("interpreter.agent", "run an interpreter: gestures + arm angles -> robot commands"),
    "robot": ("robot_agents.cli", "run a robot agent: robot rover|arm|hand --id ID"),
    "hand-tracking": ("hand_tracking.agent", "seed 004: hand landmarks (file, sim, MediaPipe) -> an arm's joints"),
    "skeleton": ("skeleton_tracking.agent", "seed 001: a person's arm joints (file, sim, MediaPipe Pose) -> an arm's joints"),
    "record": ("fleet.record_cli", "record Zenoh traffic to MCAP (and `record repair|export`)"),
    "replay": ("fleet.replay", "republish an MCAP recording as live data"),
    "viz": ("fleet.viz", "turn a recording (or live traffic) into a rerun recording"),
    "foxglove": ("fleet.foxglove_live", "serve live traffic to the Foxglove app over its WebSocket protocol"),
    "status": ("sleevelink.status", "show every live agent and its status"),
    "router": ("sleevelink.router", "run an embedded Zenoh router"),
    "up": ("sleevelink.launcher", "start a deployment manifest as separate processes"),
    "estop": ("sleevelink.estop", "engage or clear the fleet-wide emergency stop"),
    "send": ("sleevelink.send", "send one command to a robot by hand: send ROBOT CTYPE NAME [--ARG V]"),
    "demo": ("sleevelink.demo", "run the three-robot field day end to end"),
    "dataset": ("sleevelink.dataset", "offline evaluation on recorded EMG datasets (--protocol stream: with the interpreter)"),
    "experiment": ("sleevelink.experiment", "closed-loop experiments of the seeds with a simulated operator"),
    "bench": ("sleevelink.bench", "benchmarks: edge, robots, recorder, fleet"),
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sleevelink",
        description="Gesture-based robot control with variable autonomy from a forearm EMG + IMU sleeve.",
        epilog="Run `sleevelink <subcommand> --help` for a subcommand's options.",
    )
    p.add_argument("--version", action="version", version=f"sleevelink {__version__}")
    sub = p.add_subparsers(dest="command", metavar="<subcommand>")
    for name, (_mod, help_) in SUBCOMMANDS.items():
        sub.add_parser(name, help=help_, add_help=False)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not argv or argv[0] in ("-h", "--help") or argv[0] == "--version":
        parser.parse_args(argv or ["--help"])
        return 0
    name, rest = argv[0], argv[1:]
    if name not in SUBCOMMANDS:
        parser.error(f"unknown subcommand {name!r}; choose from {', '.join(SUBCOMMANDS)}")
    module = importlib.import_module(SUBCOMMANDS[name][0])
    try:
        return int(module.main(rest) or 0)
    except (SessionError, ProtocolError) as e:
        print(f"sleevelink {name}: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
