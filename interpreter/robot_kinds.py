"""Where the interpreter learns what each robot kind accepts: capability tables.

A robot kind's table (protocol/capabilities.py) is declared once, with the
robot's code, and advertised in the robot's status. The interpreter, a
separate service, checks its command sets at load time against tables it
reads, in rising precedence:

1. ``command_sets/robot_kinds.yaml``, shipped for the known kinds (it is the
   output of ``sleevelink robot --capabilities``; a test keeps it identical);
2. the files a command-set file lists under ``robot_kinds:`` (paths relative
   to it): how a command set brings a kind the interpreter has never heard of;
3. what the caller passes: ``sleevelink interpreter --robot-kinds FILE``, or
   the tables the configured robots advertise in their status
   (``--ask-robots``).

A file holds ``{kinds: [TABLE, ...]}`` or one ``TABLE`` (``{kind, commands}``,
e.g. a robot's ``status["capabilities"]``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from protocol.capabilities import Capabilities, from_json
from protocol.yamlfile import Where, read

SHIPPED = Path(__file__).parent / "command_sets" / "robot_kinds.yaml"


class ConfigError(ValueError):
    """A command-set (or robot kinds) file that cannot be used; the message names file, line and field."""


@dataclass(frozen=True)
class KnownKinds:
    """kind -> capability table, and where each came from (for messages)."""

    tables: dict[str, Capabilities] = field(default_factory=dict)
    sources: dict[str, str] = field(default_factory=dict)

    def get(self, kind: str) -> Capabilities | None:
        return self.tables.get(kind)

    def merged(self, other: KnownKinds | None) -> KnownKinds:
        if other is None:
            return self
        return KnownKinds({**self.tables, **other.tables}, {**self.sources, **other.sources})

    def missing(self, kind: str) -> str:
        return (f"no capability table for robot kind {kind!r} (known: {', '.join(self.tables) or 'none'}); "
                f"list its file under robot_kinds:, or pass --robot-kinds FILE or --ask-robots "
                f"(`sleevelink robot --capabilities {kind}` prints a built-in kind's table)")


def load_file(path: str | Path) -> KnownKinds:
    """The tables of one file; an error names the file, line and field."""
    doc, where = read(path, "robot kinds", ConfigError)
    many = isinstance(doc, dict) and set(doc) == {"kinds"} and isinstance(doc["kinds"], list)
    items = [(("kinds", i), t) for i, t in enumerate(doc["kinds"])] if many else [((), doc)]
    out = KnownKinds()
    for path_, table in items:
        caps = _table(table, where.at(*path_))
        out.tables[caps.kind] = caps
        out.sources[caps.kind] = f"{where.file}:{where.line(path_)}"
    return out


def _table(table: Any, where: Where) -> Capabilities:
    try:
        return from_json(table, "")
    except ValueError as e:
        problem = str(e).removeprefix(": ").removeprefix(".")
        # name the line of the command that failed: check them one at a time
        commands = table.get("commands") if isinstance(table, dict) else None
        for i, c in enumerate(commands if isinstance(commands, list) else []):
            try:
                from_json({"kind": table.get("kind"), "commands": [c]}, "")
            except ValueError as one:
                raise where.error(["commands", i], str(one).split("commands[0]: ", 1)[-1]) from None
        raise where.error([], problem) from None


def load_robot_kinds(listed: list[str], base_dir: Path, where: Where) -> KnownKinds:
    """The shipped tables, then those of the files a command-set file lists."""
    known = load_file(SHIPPED)
    for i, name in enumerate(listed):
        path = base_dir / name
        if not path.is_file():
            raise where.error([i], f"no robot kinds file {path}")
        known = known.merged(load_file(path))
    return known


def from_status(tables: dict[str, Any], where: str) -> KnownKinds:
    """Tables the robots advertise (their status ``capabilities``), by robot id."""
    out = KnownKinds()
    for rid, data in tables.items():
        try:
            caps = from_json(data, f"{where} {rid}: capabilities")
        except ValueError as e:
            raise ConfigError(str(e)) from None
        out.tables[caps.kind] = caps
        out.sources[caps.kind] = f"status of robot {rid}"
    return out
