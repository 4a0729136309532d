"""`sleevelink robot <kind> --id ID ...`: dispatch to the shell for one robot kind.

``sleevelink robot --capabilities [KIND...]`` prints the capability tables
(YAML) of the kinds named, or of every known kind: the file the interpreter
ships for the known kinds is this output.
"""

from __future__ import annotations

import ctypes
import os
import sys

import yaml

from .registry import capabilities, kinds


def capability_tables(names: list[str]) -> str:
    """The tables as YAML (``{kinds: [...]}``), read back by the interpreter."""
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)  # pybullet's C library prints its build time on stdout when imported
    try:
        tables = [capabilities(k).to_json() for k in dict.fromkeys(names or kinds())]
    finally:
        ctypes.CDLL(None).fflush(None)  # the C library's buffer goes to stderr too
        os.dup2(saved, 1)
        os.close(saved)
    return yaml.safe_dump({"kinds": tables}, sort_keys=False, width=100, allow_unicode=True)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(f"usage: sleevelink robot {{{','.join(kinds())}}} --id ID [--world FILE] "
              "[--realtime-factor F] [--deadman-ms N] ...\n"
              "       sleevelink robot --capabilities [KIND ...]\n"
              "Run `sleevelink robot <kind> --help` for a kind's options.")
        return 0 if argv else 2
    try:
        if argv[0] == "--capabilities":
            sys.stdout.write(capability_tables(argv[1:]))
            return 0
        if argv[0] not in kinds():
            raise ValueError(f"unknown robot kind {argv[0]!r}; choose from {', '.join(kinds())}")
    except ValueError as e:
        print(f"sleevelink robot: {e}", file=sys.stderr)
        return 2
    from .shell import run
    return run(argv[0], argv[1:])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
