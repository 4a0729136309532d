"""The one writer of every ``--json PATH`` a report, bench or evaluation takes.

``json_out`` is the flag's argparse type: it makes the folder and checks that the file can
be written when the command line is parsed, so a bad path is one line before a long run
rather than a traceback that loses its results. ``write_json`` makes the folder too (a
caller without the flag) and ends every file with a newline, in the same layout.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any


def json_out(text: str) -> Path:
    """argparse type of a ``--json`` flag: the path, its folder made, known to be writable."""
    path = Path(text)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise argparse.ArgumentTypeError(f"{text}: cannot make its folder ({e.strerror})") from None
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: is a folder, not a file")
    if not os.access(path if path.exists() else path.parent, os.W_OK):
        raise argparse.ArgumentTypeError(f"{text}: not writable")
    return path


def write_json(path: str | Path, obj: Any, *, indent: int = 2, default=None) -> Path:
    """Write ``obj`` as JSON to ``path``, its parent folders made; return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj, indent=indent, default=default) + "\n")
    return path
