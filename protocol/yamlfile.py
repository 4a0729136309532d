"""Reading a YAML file into its declared Struct, with errors as ``file:line: field: problem``.

Every YAML file kind (command sets, worlds, manifests, host manifests, operator
scripts, scenarios, vocabularies) declares its fields once as msgspec Structs
(protocol.schema types). :func:`load` parses the file keeping the line of every
value, converts the document to the Struct, and turns a refusal into one line
naming the file, the line and the field. Checks that span fields (a robot a set
names must exist, ...) raise ``where.error(path, problem)`` with the same shape.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import msgspec
import yaml

from .schema import dotted, explain

T = TypeVar("T")


class YamlFileError(ValueError):
    """The file cannot be read, is not YAML or does not fit its schema; names the file and line."""


class Where:
    """The lines of a parsed document: ``error(path, problem)`` names file, line and field."""

    def __init__(self, file: str, lines: dict[tuple, int] | None = None,
                 error: type[Exception] = YamlFileError, prefix: tuple = ()):
        self.file = file
        self.lines = lines or {}
        self.error_type = error
        self.prefix = prefix

    def at(self, *path: Any) -> Where:
        """The same file seen from the sub-document at ``path`` (a section read on its own)."""
        return Where(self.file, self.lines, self.error_type, (*self.prefix, *path))

    def line(self, path: tuple | list) -> int | None:
        """The line of the value at ``path`` (or of its nearest enclosing value)."""
        path = (*self.prefix, *path)
        while path not in self.lines and path:
            path = path[:-1]
        return self.lines.get(path)

    def error(self, path: tuple | list, problem: str) -> Exception:
        line = self.line(path)
        at = f"{self.file}:{line}" if line is not None else self.file
        field = dotted([*self.prefix, *path])
        return self.error_type(f"{at}: {field}: {problem}" if field else f"{at}: {problem}")


def read(path: str | Path, what: str, error: type[Exception] = YamlFileError) -> tuple[Any, Where]:
    """The parsed document and where each value is; errors read ``<what> PATH[:LINE]: problem``."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise error(f"{what} {path}: cannot read ({e.strerror})") from None
    loader = yaml.SafeLoader(text)
    lines: dict[tuple, int] = {}
    try:
        node = loader.get_single_node()
        doc = loader.construct_document(node) if node is not None else None
        _walk(loader, node, (), lines)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None) or getattr(e, "context_mark", None)
        line = f":{mark.line + 1}" if mark else ""
        problem = getattr(e, "problem", None) or getattr(e, "context", None) or e
        raise error(f"{what} {path}{line}: not valid YAML ({problem})") from None
    finally:
        loader.dispose()
    return doc, Where(str(path), lines, error)


def _walk(loader: yaml.SafeLoader, node: yaml.Node | None, path: tuple, lines: dict[tuple, int]) -> None:
    if node is None:
        return
    lines[path] = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        seen: set = set()
        for knode, vnode in node.value:
            key = loader.construct_object(knode, deep=True)
            if key in seen:
                raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", knode.start_mark)
            seen.add(key)
            _walk(loader, vnode, (*path, key), lines)
    elif isinstance(node, yaml.SequenceNode):
        for i, vnode in enumerate(node.value):
            _walk(loader, vnode, (*path, i), lines)


def convert(doc: Any, type_: type[T], where: Where) -> T:
    """``doc`` as ``type_``, or where.error naming the first field that does not fit."""
    try:
        return msgspec.convert(doc, type_)
    except msgspec.ValidationError as e:
        path, problem = explain(e, doc, type_)
        raise where.error(path, problem) from None


def load(path: str | Path, type_: type[T], what: str,
         error: type[Exception] = YamlFileError) -> tuple[T, Where, Any]:
    """A YAML file as its Struct ``type_``; also its Where and the plain document."""
    doc, where = read(path, what, error)
    return convert(doc, type_, where), where, doc

