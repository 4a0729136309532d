"""Run the test suite while every core is kept busy: one CPU-bound process per core.

    python tests/under_load.py [--hogs N] [--timeout S] [-- PYTEST ARGS...]

`make test-under-load` runs it. The hogs start before pytest and run for the whole
suite; they are this script's children, killed when pytest ends, fails, times out
or this script is interrupted, so none outlives it. What it prints last: the suite's
exit code, its wall time and the load average at the end.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time

HOG = "while True: pass"


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="tests/under_load.py", description=__doc__.splitlines()[0])
    p.add_argument("--hogs", type=int, default=os.cpu_count() or 1, help="CPU-bound processes (default: one per core)")
    p.add_argument("--timeout", type=float, default=3600.0, help="seconds before the suite is stopped (default 3600)")
    p.add_argument("pytest_args", nargs="*", help="passed to pytest (put them after --)")
    args = p.parse_args(argv)
    hogs = [subprocess.Popen([sys.executable, "-c", HOG], stdin=subprocess.DEVNULL) for _ in range(args.hogs)]
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    start = time.monotonic()
    code = 1
    try:
        print(f"under load: {len(hogs)} CPU-bound process(es) on {os.cpu_count()} core(s)", flush=True)
        code = subprocess.run([sys.executable, "-m", "pytest", *args.pytest_args], timeout=args.timeout).returncode
    except subprocess.TimeoutExpired:
        print(f"under load: the suite did not finish in {args.timeout:.0f} s", flush=True)
    finally:
        for h in hogs:
            h.kill()
        for h in hogs:
            h.wait()
    print(f"under load: pytest exit {code} after {time.monotonic() - start:.0f} s with {len(hogs)} hog(s);"
          f" load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    return code


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
