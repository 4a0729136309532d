"""Reading a YAML file (manifest, scenario, operator script, vocabulary) with one clear error."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml


class YamlFileError(ValueError):
    """The file cannot be read or is not YAML; the message names the file (and line)."""


def read_yaml(path: str | Path, what: str) -> Any:
    """The parsed document; errors read ``<what> PATH:LINE: not valid YAML (problem)``."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise YamlFileError(f"{what} {path}: cannot read ({e.strerror})") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = f":{mark.line + 1}" if mark else ""
        raise YamlFileError(f"{what} {path}{line}: not valid YAML ({getattr(e, 'problem', e)})") from None
