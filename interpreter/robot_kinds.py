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

from .yamlnode import ConfigError, Node, load_yaml

SHIPPED = Path(__file__).parent / "command_sets" / "robot_kinds.yaml"


@dataclass(frozen=True)
class KnownKinds:
    """kind -> capability table, and where each came from (for messages)."""

    tables: dict[str, Capabilities] = field(default_factory=dict)
    sources: dict[str, str] = field(default_factory=dict)

    def get(self, kind: str) -> Capabilities | None:
        return self.tables.get(kind)

    def merged(self, other: "KnownKinds | None") -> "KnownKinds":
        if other is None:
            return self
        return KnownKinds({**self.tables, **other.tables}, {**self.sources, **other.sources})

    def missing(self, kind: str) -> str:
        return (f"no capability table for robot kind {kind!r} (known: {', '.join(self.tables) or 'none'}); "
                f"list its file under robot_kinds:, or pass --robot-kinds FILE or --ask-robots "
                f"(`sleevelink robot --capabilities {kind}` prints a built-in kind's table)")


def tables_of(node: Node) -> KnownKinds:
    """The tables in one parsed file; an error names the file, line and field."""
    items = node.req("kinds").seq() if node.is_map() and node.has("kinds") else [node]
    out = KnownKinds()
    for item in items:
        caps = _table(item)
        out.tables[caps.kind] = caps
        out.sources[caps.kind] = f"{item.file}:{item.line}"
    return out


def _table(item: Node) -> Capabilities:
    item.mapping(("kind", "commands"))
    raw: dict[str, Any] = item.plain()
    try:
        return from_json(raw, item.field or "capabilities")
    except ValueError as e:
        # name the line of the command that failed: check them one at a time
        for i, c in enumerate(item.req("commands").seq()):
            try:
                from_json({"kind": raw["kind"], "commands": [c.plain()]})
            except ValueError as one:
                raise c.error(str(one).split(": ", 1)[-1].removeprefix("commands[0]: ")) from None
        raise item.error(str(e)) from None


def load_file(path: str | Path) -> KnownKinds:
    return tables_of(load_yaml(path))


def load_robot_kinds(listed: Node | None, base_dir: Path) -> KnownKinds:
    """The shipped tables, then those of the files a command-set file lists."""
    known = load_file(SHIPPED)
    if listed is None:
        return known
    for entry in listed.seq():
        path = base_dir / entry.string()
        try:
            known = known.merged(load_file(path))
        except ConfigError as e:
            if not path.exists():
                raise entry.error(f"no robot kinds file {path}") from None
            raise e
    return known


def from_status(tables: dict[str, Any], where: str) -> KnownKinds:
    """Tables the robots advertise (their status ``capabilities``), by robot id."""
    out = KnownKinds()
    for rid, data in tables.items():
        try:
            caps: Capabilities = from_json(data, f"{where} {rid}: capabilities")
        except ValueError as e:
            raise ConfigError(str(e)) from None
        out.tables[caps.kind] = caps
        out.sources[caps.kind] = f"status of robot {rid}"
    return out
