"""`sleevelink send ROBOT CTYPE NAME [--ARG VALUE ...] [--repeat-hz H --for S]`: one command by hand.

The shell's `ros2 topic pub` for sleevelink robots, for debugging and scripts:

    sleevelink send rover1 VJ drive --linear 0.5 --angular 0 --repeat-hz 20 --for 3
    sleevelink send arm1 SP home
    sleevelink send rover1 PG goal --position 6,-1.5,0

Arguments are checked before anything is sent, against capability tables
(protocol/capabilities.py): first offline, against the known robot kinds (a
kind that takes the command must take these arguments), then against the
table the robot itself advertises in its status. Every argument it requires
must be given, and no other; values are read as YAML scalars (``0.5``,
``true``, ``cube``) or comma-separated numbers (``6,-1.5,0``) and checked by
the argument's own spec. Each command carries its own ``seq``
(1, 2, ... per run, source ``send:<host>:<pid>``), ``t_ns`` and ``ttl_ms``, so
a robot's gate treats it like any interpreter's. With ``--repeat-hz`` the
command is sent at that rate for ``--for`` seconds and then simply stops: a
continuous command (VJ) then ends by the robot's deadman, as when an operator
lets go.
"""

from __future__ import annotations

import argparse
import os
import socket
import sys
import time
from typing import Any

import yaml

from protocol.capabilities import Capabilities, check_ctype, from_json
from protocol.keys import Keys, check_id
from protocol.messages import RobotCommand, encode
from protocol.schema import ProtocolError
from robot_agents.registry import capabilities, kinds
from runtime.discovery import query_status
from runtime.session import ZenohSettings, add_zenoh_args

from .status import DEFAULT_CONNECT


class SendError(ValueError):
    """A command line that names a command or argument the robot cannot take."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sleevelink send", description=__doc__.splitlines()[0],
                                epilog="Command arguments follow NAME as --ARG VALUE pairs.",
                                allow_abbrev=False)
    p.add_argument("robot", help="robot id, e.g. rover1")
    p.add_argument("ctype", help="command type (autonomy level), e.g. VJ, SP, PG")
    p.add_argument("name", help="command name, e.g. drive, stop, home, goal")
    p.add_argument("--repeat-hz", type=float, default=0.0, metavar="H",
                   help="send again at H Hz (default: once)")
    p.add_argument("--for", dest="duration", type=float, default=1.0, metavar="S",
                   help="with --repeat-hz: for S seconds (default 1)")
    p.add_argument("--ttl-ms", type=int, default=500, help="each command's time to live (default 500)")
    p.add_argument("--no-check", action="store_true",
                   help="send even when the robot does not answer its status query")
    p.add_argument("--status-timeout", type=float, default=2.0, metavar="S")
    add_zenoh_args(p)
    return p


def known_table(ctype: str, name: str) -> Capabilities:
    """The first known robot kind's table that takes (ctype, name) (the offline check)."""
    for kind in kinds():
        caps = capabilities(kind)
        if (ctype, name) in caps:
            return caps
    raise SendError(f"{ctype} {name}: no known robot kind takes it ({', '.join(kinds())})")


def check_against(table: Capabilities, ctype: str, name: str, given: dict[str, Any]) -> dict[str, Any]:
    """The args checked by ``table``'s spec; errors name the flag (``--linear: ...``)."""
    try:
        checked = table.check(ctype, name, given, "args")
    except ProtocolError as e:
        raise SendError(str(e).replace("args.", "--", 1)) from None
    return {k: list(v) if isinstance(v, tuple) else v for k, v in checked.items()}


def parse_value(text: str) -> Any:
    """`0.5` -> 0.5, `true` -> True, `6,-1.5,0` -> [6, -1.5, 0], `cube` -> 'cube'."""
    if "," in text and not text.lstrip().startswith("["):
        text = f"[{text}]"
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def parse_command_args(ctype: str, name: str, tokens: list[str],
                       table: Capabilities | None = None) -> dict[str, Any]:
    """``--ARG VALUE`` pairs checked against the command's argument specs in ``table``
    (default: the first known kind that takes the command)."""
    table = table or known_table(ctype, name)
    given: dict[str, Any] = {}
    i = 0
    while i < len(tokens):
        tok = tokens[i]
        if not tok.startswith("--") or len(tok) < 3:
            raise SendError(f"{tok!r}: expected --ARG VALUE after the command name")
        key, eq, val = tok[2:].partition("=")
        key = key.replace("-", "_")
        if not eq:
            if i + 1 >= len(tokens):
                raise SendError(f"--{key}: missing value")
            val = tokens[i + 1]
            i += 1
        i += 1
        given[key] = parse_value(val)
    return check_against(table, ctype, name, given)


class Sender:
    """Numbers and stamps each command; one sender is one command source."""

    def __init__(self, robot: str, ctype: str, name: str, args: dict, ttl_ms: int):
        self.robot, self.ctype, self.name, self.args, self.ttl_ms = robot, ctype, name, args, ttl_ms
        self.source = f"send:{socket.gethostname()}:{os.getpid()}"
        self.seq = 0

    def next(self, now_ns: int) -> RobotCommand:
        self.seq += 1
        cmd = RobotCommand(seq=self.seq, t_ns=now_ns, ctype=self.ctype, name=self.name,
                           args=dict(self.args), ttl_ms=self.ttl_ms, source=self.source,
                           decision_t_ns=now_ns)
        cmd.validate()
        return cmd


def run(args, cmd_args: dict) -> int:
    keys = Keys(args.namespace)
    args.connect = args.connect or [DEFAULT_CONNECT]
    args.mode = args.mode or "client"
    sender = Sender(args.robot, args.ctype, args.name, cmd_args, args.ttl_ms)
    with ZenohSettings.from_args(args).open() as session:
        if not args.no_check:
            st = query_status(session, keys, "robot", args.robot, args.status_timeout)
            if st is None:
                print(f"sleevelink send: robot {args.robot!r} does not answer on "
                      f"{keys.status('robot', args.robot)} (is it running? --no-check sends anyway)",
                      file=sys.stderr)
                return 2
            try:  # the robot's own word on what it takes
                table = from_json(st.get("capabilities"), f"robot {args.robot}: capabilities")
                sender.args = check_against(table, args.ctype, args.name, sender.args)
            except (SendError, ValueError) as e:
                print(f"sleevelink send: robot {args.robot}: {e}", file=sys.stderr)
                return 2
        pub = session.declare_publisher(keys.robot_cmd(args.robot), express=True)
        period = 1.0 / args.repeat_hz if args.repeat_hz > 0 else 0.0
        start = time.monotonic()
        end = start + (args.duration if period else 0.0)
        nxt = start
        while True:
            pub.put(encode(sender.next(time.time_ns())))
            if not period:
                break
            nxt += period
            if nxt > end:
                break
            time.sleep(max(0.0, nxt - time.monotonic()))
        time.sleep(0.1)  # let the last put leave before the session closes
        pub.undeclare()
    what = f"{args.ctype} {args.name}"
    print(f"sent {sender.seq} x {what} to {keys.robot_cmd(args.robot)} "
          f"(seq 1..{sender.seq}, ttl {args.ttl_ms} ms, source {sender.source})")
    return 0


def split_argv(parser: argparse.ArgumentParser, argv: list[str]) -> tuple[list[str], list[str]]:
    """(the sender's own flags and positionals, the command's --ARG VALUE tokens).

    Split by hand rather than with parse_known_args, which would read a negative
    value (``--angular -0.5``) as a stray positional."""
    takes_value = {o: a.nargs != 0 for a in parser._actions for o in a.option_strings}
    own, cmd = [], []
    i = 0
    while i < len(argv):
        tok = argv[i]
        flag = tok.split("=", 1)[0]
        if flag in takes_value:
            own.append(tok)
            if takes_value[flag] and "=" not in tok and i + 1 < len(argv):
                own.append(argv[i + 1])
                i += 1
        elif tok.startswith("--"):
            cmd.append(tok)
            if "=" not in tok and i + 1 < len(argv):
                cmd.append(argv[i + 1])
                i += 1
        else:
            own.append(tok)
        i += 1
    return own, cmd


def main(argv: list[str]) -> int:
    parser = build_parser()
    own, rest = split_argv(parser, list(argv))
    args = parser.parse_args(own)
    try:
        check_id(args.robot, "robot")
        check_ctype(args.ctype)
        if args.repeat_hz < 0 or args.repeat_hz > 1000:
            raise SendError(f"--repeat-hz {args.repeat_hz}: must be in [0, 1000]")
        if args.repeat_hz and args.duration <= 0:
            raise SendError(f"--for {args.duration}: must be > 0")
        if not 1 <= args.ttl_ms <= 600_000:
            raise SendError(f"--ttl-ms {args.ttl_ms}: must be in [1, 600000]")
        cmd_args = parse_command_args(args.ctype, args.name, rest)
    except (SendError, ValueError) as e:
        print(f"sleevelink send: {e}", file=sys.stderr)
        return 2
    return run(args, cmd_args)
