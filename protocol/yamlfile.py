"""Reading a YAML file (manifest, scenario, operator script, vocabulary) with one clear error."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml


class YamlFileError(ValueError):
    """The file cannot be read or is not YAML; the message names the file (and line)."""


def read_yaml(path: str | Path, what: str, loader: type = yaml.SafeLoader) -> Any:
    """The parsed document; errors read ``<what> PATH:LINE: not valid YAML (problem)``.

    ``loader``: a SafeLoader subclass (e.g. one that keeps line numbers)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise YamlFileError(f"{what} {path}: cannot read ({e.strerror})") from None
    try:
        return yaml.load(text, Loader=loader)  # noqa: S506 - callers pass SafeLoader subclasses
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None) or getattr(e, "context_mark", None)
        line = f":{mark.line + 1}" if mark else ""
        problem = getattr(e, "problem", None) or getattr(e, "context", None) or e
        raise YamlFileError(f"{what} {path}{line}: not valid YAML ({problem})") from None
