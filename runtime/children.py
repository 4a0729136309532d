"""Child processes a tool or a test starts: stopped the one way, politely first."""

from __future__ import annotations

import subprocess


def stop(proc: subprocess.Popen, grace_s: float = 5.0) -> int:
    """SIGTERM, up to ``grace_s`` for a clean exit (an agent closes its session), then SIGKILL.
    The exit code."""
    if proc.poll() is None:
        proc.terminate()
    try:
        return proc.wait(grace_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait(grace_s)
