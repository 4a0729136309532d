"""`sleevelink up MANIFEST`: start a deployment locally, one OS process per agent.

Logs of every agent are forwarded prefixed by its id; a crash is reported with
its exit code (restarted only if the manifest says ``restart: on-failure``);
Ctrl-C / SIGTERM stops every agent (SIGTERM, then SIGKILL after a grace
period) and leaves no process behind.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field

import deploy

from .manifest import AgentSpec, Manifest, ManifestError, load_manifest

EXECUTABLE = [sys.executable, "-m", "sleevelink.cli"]
GRACE_S = 3.0
RESTART_BACKOFF_S = 1.0


class LaunchError(RuntimeError):
    """An agent's program could not be started; the message names it."""


@dataclass
class Child:
    spec: AgentSpec
    argv: list[str]
    proc: subprocess.Popen | None = None
    restarts: int = 0
    exit_codes: list[int] = field(default_factory=list)

    @property
    def label(self) -> str:
        return f"{self.spec.service}:{self.spec.id}"


class Launcher:
    def __init__(self, manifest: Manifest, out=None, env: dict[str, str] | None = None):
        self.manifest = manifest
        self.out = out or sys.stdout
        self.env = {**os.environ, **(env or {})}
        self.children = [Child(a, manifest.command(a, EXECUTABLE)) for a in manifest.agents]
        self._stopping = threading.Event()
        self._print_lock = threading.Lock()

    def say(self, label: str, line: str) -> None:
        with self._print_lock:
            self.out.write(f"[{label}] {line}\n")
            self.out.flush()

    def start(self) -> None:
        """Start every agent; if one cannot be started, stop those already running and say why."""
        for c in self.children:
            try:
                self._spawn(c)
            except OSError as e:
                self.stop()
                raise LaunchError(f"cannot start {c.label} ({' '.join(c.argv[:2])}): {e.strerror}") from None

    def _spawn(self, c: Child) -> None:
        env = {**self.env, **c.spec.env, "PYTHONUNBUFFERED": "1"}
        nice = c.spec.nice
        c.proc = subprocess.Popen(c.argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                  stdin=subprocess.DEVNULL, env=env, start_new_session=True,
                                  text=True, errors="replace", preexec_fn=(lambda: _renice(nice)) if nice else None)
        self.say("up", f"started {c.label} pid {c.proc.pid}" + (f" nice {nice}" if nice else ""))
        threading.Thread(target=self._forward, args=(c, c.proc), daemon=True).start()

    def _forward(self, c: Child, proc: subprocess.Popen) -> None:
        for line in proc.stdout:
            self.say(c.spec.id, line.rstrip("\n"))

    def poll(self) -> None:
        """Report exits; restart those that asked for it."""
        for c in self.children:
            if c.proc is None or c.proc.poll() is None:
                continue
            code = c.proc.returncode
            c.exit_codes.append(code)
            c.proc = None
            if self._stopping.is_set():
                continue
            if code != 0:
                self.say("up", f"{c.label} crashed with exit code {code}")
                if c.spec.restart == "on-failure":
                    c.restarts += 1
                    self.say("up", f"restarting {c.label} (restart {c.restarts}, manifest asks for it)")
                    time.sleep(RESTART_BACKOFF_S)
                    self._spawn(c)
            else:
                self.say("up", f"{c.label} exited")

    def running(self) -> list[Child]:
        return [c for c in self.children if c.proc is not None and c.proc.poll() is None]

    def stop(self) -> None:
        self._stopping.set()
        live = self.running()
        for c in live:
            _signal_group(c.proc, signal.SIGTERM)
        deadline = time.monotonic() + GRACE_S
        while time.monotonic() < deadline and any(c.proc.poll() is None for c in live):
            time.sleep(0.05)
        for c in live:
            if c.proc.poll() is None:
                self.say("up", f"{c.label} did not stop in {GRACE_S:.0f} s: killing it")
                _signal_group(c.proc, signal.SIGKILL)
                c.proc.wait(timeout=5)
            else:  # reap any grandchildren left in its group
                _signal_group(c.proc, signal.SIGKILL)
        self.poll()

    def run(self) -> int:
        """Run until a signal or until every agent has exited."""
        def _handler(signum, _frame):
            self._stopping.set()
        signal.signal(signal.SIGINT, _handler)
        signal.signal(signal.SIGTERM, _handler)
        try:
            self.start()
        except LaunchError as e:
            self.say("up", str(e))
            return 2
        while not self._stopping.is_set():
            self.poll()
            if not self.running() and all(c.proc is None for c in self.children):
                break
            self._stopping.wait(0.2)
        stopped_by_signal = self._stopping.is_set()
        self.stop()
        self.say("up", "all agents stopped")
        crashed = [c for c in self.children if any(code not in (0, -15) for code in c.exit_codes)]
        return 0 if stopped_by_signal or not crashed else 1


def _renice(n: int) -> None:
    """In the child before exec: a higher priority (n < 0) needs CAP_SYS_NICE; without it the
    agent says so (its first line of output) and runs at its parent's priority."""
    try:
        os.nice(n)
    except PermissionError:
        os.write(2, f"nice {n} not permitted (it needs CAP_SYS_NICE): running at nice {os.nice(0)}\n".encode())


def _signal_group(proc: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(proc.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="sleevelink up", description=__doc__.splitlines()[0])
    p.add_argument("manifest", help="deployment manifest (YAML), or an installed one by name: "
                   + ", ".join(deploy.names("manifests")))
    p.add_argument("--dry-run", action="store_true", help="print each agent's command line and exit")
    args = p.parse_args(argv)
    try:
        manifest = load_manifest(deploy.find("manifests", args.manifest))
    except ManifestError as e:
        print(f"sleevelink up: {e}", file=sys.stderr)
        return 2
    launcher = Launcher(manifest)
    if args.dry_run:
        for c in launcher.children:
            print(" ".join(c.argv))
        return 0
    return launcher.run()
