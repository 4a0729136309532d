"""The one writer of every ``--json PATH`` a report, bench or evaluation takes.

It makes the folder first, so ``make bench`` and ``--json out/x/report.json`` work on a
fresh checkout, and every file ends with a newline in the same layout.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def write_json(path: str | Path, obj: Any, *, indent: int = 2, default=None) -> Path:
    """Write ``obj`` as JSON to ``path``, its parent folders made; return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj, indent=indent, default=default) + "\n")
    return path
