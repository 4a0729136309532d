"""Confirmation before autonomy, on the robot: a stored procedure or a goal that waits for a confirm.

The interpreter sends an SP or PG command with ``args.confirm = "pending"`` (and
``confirm_timeout_ms``) when its command set asks for a confirm gesture. The
robot does not move: it keeps the command, shows it in its state
(``extra.pending``: type, name, arguments such as the goal position, time left)
so that a viewer can draw the pending goal, and starts it on ``CTL confirm``
from the same source within the timeout. ``CTL cancel``, STOP, the e-stop and
the timeout drop it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import msgspec

from protocol.messages import RobotCommand

CONFIRM_FLAGS = ("confirm", "confirm_timeout_ms")
DEFAULT_TIMEOUT_MS = 3000.0


@dataclass
class Pending:
    cmd: RobotCommand | None = None
    expires_ns: int = 0

    def hold(self, cmd: RobotCommand, now_ns: int) -> tuple[str, str, dict]:
        timeout = float(cmd.args.get("confirm_timeout_ms", DEFAULT_TIMEOUT_MS))
        args = {k: v for k, v in cmd.args.items() if k not in CONFIRM_FLAGS}
        self.cmd = msgspec.structs.replace(cmd, args=args)
        self.expires_ns = now_ns + int(timeout * 1e6)
        return ("pending", f"{cmd.ctype} {cmd.name} waits for a confirm from {cmd.source}",
                {"ctype": cmd.ctype, "name": cmd.name, "args": args, "timeout_ms": timeout})

    def confirm(self, source: str, now_ns: int) -> tuple[RobotCommand | None, tuple[str, str, dict]]:
        """The command to start now (or None) and the event that says so."""
        cmd = self.cmd
        if cmd is None or cmd.source != source:
            return None, ("cmd_rejected", f"confirm from {source}: nothing pending", {"ctype": "CTL"})
        self.cmd = None
        if now_ns > self.expires_ns:
            return None, ("pending_expired", f"{cmd.ctype} {cmd.name}: confirm came too late", {})
        return cmd, ("confirmed", f"{cmd.ctype} {cmd.name}", {})

    def drop(self) -> bool:
        had = self.cmd is not None
        self.cmd = None
        return had

    def expire(self, now_ns: int) -> list[tuple[str, str, dict]]:
        if self.cmd is None or now_ns <= self.expires_ns:
            return []
        cmd, self.cmd = self.cmd, None
        return [("pending_expired", f"{cmd.ctype} {cmd.name}: no confirm in time", {})]

    def state(self, now_ns: int) -> dict[str, Any] | None:
        if self.cmd is None:
            return None
        return {"ctype": self.cmd.ctype, "name": self.cmd.name, "args": dict(self.cmd.args),
                "source": self.cmd.source, "remaining_ms": round(max(0.0, (self.expires_ns - now_ns) / 1e6), 1)}
