"""`sleevelink dataset`: the sleeve's offline evaluation, and the stream protocol that needs the interpreter too.

``dataset eval PATH --protocol stream`` runs the sleeve core and the interpreter
core together (sleevelink/stream_eval.py), which only the composition root may
do; every other action and protocol is the sleeve's own (sleeve_edge/dataset_cli.py).
"""

from __future__ import annotations

import sys

from sleeve_edge import dataset_cli

from . import stream_eval


def is_stream(argv: list[str]) -> bool:
    if not argv or argv[0] != "eval":
        return False
    for i, a in enumerate(argv):
        if a == "--protocol" and i + 1 < len(argv):
            return argv[i + 1] == "stream"
        if a.startswith("--protocol="):
            return a.split("=", 1)[1] == "stream"
    return False


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if is_stream(argv):
        return stream_eval.main(argv[1:])
    return dataset_cli.main(argv)
