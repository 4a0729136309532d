"""`sleevelink robot <kind> --id ID ...`: dispatch to the shell for one robot kind."""

from __future__ import annotations

import sys

from .registry import KINDS


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(f"usage: sleevelink robot {{{','.join(KINDS)}}} --id ID [--world FILE] "
              "[--realtime-factor F] [--deadman-ms N] ...\n"
              "Run `sleevelink robot <kind> --help` for a kind's options.")
        return 0 if argv else 2
    kind = argv[0]
    if kind not in KINDS:
        print(f"sleevelink robot: unknown robot kind {kind!r}; choose from {', '.join(KINDS)}",
              file=sys.stderr)
        return 2
    from .shell import run
    return run(kind, argv[1:])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
