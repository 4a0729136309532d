"""`sleevelink robot <kind> --id ID [--backend pybullet|ros2] ...`: dispatch to the shell
for one robot kind and backend (a PyBullet world, or a real robot over ROS 2)."""

from __future__ import annotations

import importlib
import sys

from .registry import KINDS

# --backend -> the shell module whose run(kind, argv) runs the agent
BACKENDS: dict[str, str] = {"pybullet": "robot_agents.shell", "ros2": "robot_agents.ros2_shell"}


def backend_of(argv: list[str]) -> str:
    for i, tok in enumerate(argv):
        if tok == "--backend" and i + 1 < len(argv):
            return argv[i + 1]
        if tok.startswith("--backend="):
            return tok.split("=", 1)[1]
    return "pybullet"


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(f"usage: sleevelink robot {{{','.join(KINDS)}}} --id ID [--backend {{{','.join(BACKENDS)}}}] "
              "[--world FILE] [--realtime-factor F] [--deadman-ms N] ...\n"
              "Run `sleevelink robot <kind> --help` for a kind's options.")
        return 0 if argv else 2
    kind = argv[0]
    if kind not in KINDS:
        print(f"sleevelink robot: unknown robot kind {kind!r}; choose from {', '.join(KINDS)}",
              file=sys.stderr)
        return 2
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
