"""One operator per robot: the robot's command lease.

A robot accepts commands only from the source (an interpreter's id) that holds
its lease. The lease is

- acquired by the first command from a source while the robot is free (or by an
  explicit ``CTL acquire``), so a lone operator never has to ask;
- renewed by every command from the holder (an idle interpreter sends
  ``CTL renew`` to keep it);
- released by ``CTL release`` (an interpreter that selects another robot sends it);
- expired after ``lease_ms`` without a command from the holder (silence: the
  holder's process died or its network went);
- taken over only explicitly, by ``CTL take_over``: the new holder gets it at
  once, and the robot logs and publishes who took it from whom.

A command from anyone else is refused with a ``lease_refused`` event naming the
holder, once per refused source per ``REFUSAL_REPEAT_NS`` (the interpreter turns it
into a cue to its operator, not a fight). The e-stop is not a command and is never
leased: anyone may e-stop. Who may *send* a robot commands at all is the router's
access control (deploy/acl/roles.yaml, ``leases``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

REFUSAL_REPEAT_NS = 1_000_000_000
DEFAULT_LEASE_MS = 3000.0
CONTROL = "CTL"
# the CTL commands every robot takes: the lease's own, and confirmation before autonomy (pending.py)
CONTROL_COMMANDS = ("acquire", "renew", "release", "take_over", "confirm", "cancel")


@dataclass
class Lease:
    lease_ms: float = 0.0                  # 0: no leases (any source commands the robot)
    holder: str = ""
    last_ns: int = 0                       # last command from the holder
    acquired_ns: int = 0
    takeovers: int = 0
    refused: int = 0
    expiries: int = 0
    _refusal_told: dict[str, int] = field(default_factory=dict)

    @property
    def enabled(self) -> bool:
        return self.lease_ms > 0

    def expired(self, now_ns: int) -> bool:
        return bool(self.holder) and now_ns - self.last_ns > self.lease_ms * 1e6

    def check(self, source: str, ctype: str, name: str, now_ns: int) -> tuple[bool, list[tuple[str, str, dict]]]:
        """(accepted, [(event, detail, data)]) for one gated command from ``source``.

        A control command (ctype CTL) is consumed here: accepted means the robot
        has nothing more to do with it.
        """
        if not self.enabled:
            return True, []
        events = expire(self, now_ns)
        if ctype == CONTROL and name == "take_over":
            previous = self.holder
            self._grant(source, now_ns)
            if previous and previous != source:
                self.takeovers += 1
                events.append(("lease_taken_over", f"{source} took over from {previous}",
                               {"holder": source, "previous": previous}))
            elif not previous:
                events.append(("lease_granted", f"{source}", {"holder": source}))
            return True, events
        if not self.holder:
            if ctype == CONTROL and name == "release":
                return True, events
            self._grant(source, now_ns)
            events.append(("lease_granted", f"{source}", {"holder": source}))
        elif source != self.holder:
            self.refused += 1
            told = self._refusal_told.get(source)
            if told is None or now_ns - told >= REFUSAL_REPEAT_NS:
                self._refusal_told[source] = now_ns
                events.append(("lease_refused", f"{ctype} {name} from {source}: leased by {self.holder}",
                               {"holder": self.holder, "refused": source}))
            return False, events
        self.last_ns = now_ns
        if ctype == CONTROL and name == "release":
            events.append(("lease_released", f"{source}", {"holder": source}))
            self.holder = ""
        return True, events

    def _grant(self, source: str, now_ns: int) -> None:
        self.holder, self.last_ns, self.acquired_ns = source, now_ns, now_ns
        self._refusal_told.pop(source, None)

    def state(self, now_ns: int) -> dict[str, Any]:
        """What the robot's state and status show."""
        if not self.enabled:
            return {"enabled": False}
        holder = "" if self.expired(now_ns) else self.holder
        left = (self.lease_ms - (now_ns - self.last_ns) / 1e6) if holder else None
        return {"enabled": True, "holder": holder, "lease_ms": self.lease_ms,
                "remaining_ms": round(left, 1) if left is not None else None,
                "takeovers": self.takeovers, "refused": self.refused, "expiries": self.expiries}


def expire(lease: Lease, now_ns: int) -> list[tuple[str, str, dict]]:
    """The holder went silent: free the robot (the control loop calls this every step)."""
    if not lease.enabled or not lease.expired(now_ns):
        return []
    holder = lease.holder
    lease.holder = ""
    lease.expiries += 1
    return [("lease_expired", f"{holder} silent for {(now_ns - lease.last_ns) / 1e6:.0f} ms", {"holder": holder})]
