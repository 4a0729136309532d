"""`sleevelink robot <kind> --id ID [--backend pybullet|ros2] ...`: dispatch to the shell
for one robot kind and backend (a PyBullet world, or a real robot over ROS 2).

``sleevelink robot --capabilities [KIND...]`` prints the capability tables
(YAML) of the kinds named, or of every known kind: the file the interpreter
ships for the known kinds is this output.
"""

from __future__ import annotations

import ctypes
import importlib
import os
import sys

import yaml

from .registry import capabilities, kinds

# --backend -> the shell module whose run(kind, argv) runs the agent
BACKENDS: dict[str, str] = {"pybullet": "robot_agents.shell", "ros2": "robot_agents.ros2_shell"}


def backend_of(argv: list[str]) -> str:
    for i, tok in enumerate(argv):
        if tok == "--backend" and i + 1 < len(argv):
            return argv[i + 1]
        if tok.startswith("--backend="):
            return tok.split("=", 1)[1]
    return "pybullet"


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
        print(f"usage: sleevelink robot {{{','.join(kinds())}}} --id ID [--backend {{{','.join(BACKENDS)}}}] "
              "[--world FILE] [--realtime-factor F] [--deadman-ms N] ...\n"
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
    kind = argv[0]
    backend = backend_of(argv[1:])
    if backend not in BACKENDS:
        print(f"sleevelink robot: unknown --backend {backend!r}; choose from {', '.join(BACKENDS)}",
              file=sys.stderr)
        return 2
    rest = argv[1:]
    if backend == "pybullet":  # the PyBullet shell has no --backend flag of its own
        rest = [t for i, t in enumerate(rest) if not (t.startswith("--backend") or
                                                       (i and rest[i - 1] == "--backend"))]
    return importlib.import_module(BACKENDS[backend]).run(kind, rest)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
