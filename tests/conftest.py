"""Shared fixtures: free loopback ports and agent processes that are always cleaned up."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import sysconfig
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from robot_agents.base import DEFAULT_DEADMAN_MS as DEADMAN_MS
from runtime.session import free_port  # noqa: F401 (tests import these two from here)
from runtime.session import loopback as endpoint  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]
SLEEVELINK = [sys.executable, "-m", "sleevelink.cli"]
# LSL discovery stays on this machine in every test and every process a test starts (they
# inherit the environment): liblsl reads this file when it first loads, before any outlet.
LSL_CONFIG = ROOT / "tests" / "data" / "lsl_api.cfg"
os.environ["LSLAPICFG"] = str(LSL_CONFIG)
# what a fresh clone does not have: a build from a copy without them cannot pick up stale files
NOT_SOURCE = (".git", ".venv", "out", "build", "*.egg-info", "__pycache__", ".pytest_cache", ".hypothesis")


class Procs:
    """Start processes in their own process group; kill every group at teardown."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen] = []

    def start(self, argv: list[str], **kw) -> subprocess.Popen:
        kw.setdefault("stdout", subprocess.PIPE)
        kw.setdefault("stderr", subprocess.STDOUT)
        kw.setdefault("text", True)
        env = {**os.environ, "PYTHONUNBUFFERED": "1", **kw.pop("env", {})}
        p = subprocess.Popen(argv, cwd=ROOT, start_new_session=True, env=env, **kw)
        self.procs.append(p)
        return p

    def sleevelink(self, *args: str, **kw) -> subprocess.Popen:
        return self.start([*SLEEVELINK, *args], **kw)

    def cleanup(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + 3
        for p in self.procs:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass


@pytest.fixture
def procs():
    ps = Procs()
    yield ps
    ps.cleanup()


def wait_for(pred, timeout: float = 10.0, what: str = "condition", interval: float = 0.05):
    deadline = time.monotonic() + timeout
    last = None
    while time.monotonic() < deadline:
        last = pred()
        if last:
            return last
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout} s waiting for {what} (last: {last!r})")


def matched_publisher(session, key: str, timeout: float = 60.0, **options):
    """A publisher on ``key`` once a subscriber matches it: a put before the route is there is
    lost, and on a busy host the route comes late (``timeout`` is a hang guard)."""
    pub = session.declare_publisher(key, **options)
    wait_for(lambda: pub.matching_status.matching, timeout=timeout, what=f"a subscriber on {key}")
    return pub


def put_when_subscribed(session, key: str, *payloads: bytes, timeout: float = 60.0) -> None:
    """Put each payload on ``key`` once an agent's subscriber matches it (matched_publisher)."""
    pub = matched_publisher(session, key, timeout)
    try:
        for payload in payloads:
            pub.put(payload)
    finally:
        pub.undeclare()


def open_client(port: int, timeout: float = 60.0):  # a hang guard: agents start slowly on a busy host
    """A Zenoh client session to a local agent, retried while the agent starts up."""
    from runtime.session import SessionError, ZenohSettings

    settings = ZenohSettings(mode="client", connect=[endpoint(port)])

    def attempt():
        try:
            return settings.open()
        except SessionError:
            return None

    return wait_for(attempt, timeout=timeout, interval=0.2, what=f"zenoh on port {port}")


ARM_HOME = (0.0, -0.6, 0.0, -2.4, 0.0, 1.8, 0.785)  # the arm agent's default world, table.yaml


def start_arm_agent(procs: Procs):
    """An arm agent ``arm1`` listening on a free port, a client session to it, and its states as
    they arrive: (port, process, session, states, subscriber). Returns once the first state is in."""
    from protocol.keys import Keys
    from protocol.messages import decode

    port = free_port()
    arm = procs.sleevelink("robot", "arm", "--id", "arm1", "--listen", endpoint(port))
    session = open_client(port, timeout=120)  # startup only: generous for a loaded machine
    states: list = []
    sub = session.declare_subscriber(Keys().robot_state("arm1"), lambda s: states.append(decode(s.payload.to_bytes())))
    wait_for(lambda: arm.poll() is not None or states, timeout=120, what="arm state")
    return port, arm, session, states, sub


def unless_starved(report) -> None:
    """Every step and no false deadman are asserted whenever the host kept the head of the control
    path on time. A sleeve further behind its sample clock than the deadman cannot keep a held
    gesture's commands fresh, so stops and lost steps then follow from the host, by design: such a
    run is reported as an expected failure with its figures (issue 11: a CPU hog at the control
    path's priority is not yet held), never passed."""
    behind = report["sleeve_behind_sample_clock_ms"]["max"]
    if behind > DEADMAN_MS:
        pytest.xfail(f"the host starved the sleeve: {behind:.0f} ms behind its sample clock (> the {DEADMAN_MS} ms "
                     f"deadman); load {report['load_average']}, yardstick {report['yardstick_pybullet_steps_per_s']}"
                     f" PyBullet steps/s; steps failed: {[s['name'] for s in report['steps'] if not s['ok']]}")


@dataclass(frozen=True)
class Installed:
    """sleevelink installed by `pip install .` (not editable) into a venv of its own."""

    venv: Path
    site: Path        # the venv's site-packages, where the installed copy must come from
    elsewhere: Path   # a directory that knows nothing of the checkout, to run it from
    env: dict         # the environment to run it with (no PYTHONPATH into the checkout)

    def run(self, *argv, timeout: float) -> subprocess.CompletedProcess:
        return subprocess.run([str(a) for a in argv], cwd=self.elsewhere, env=self.env, capture_output=True,
                              text=True, timeout=timeout)


@pytest.fixture(scope="session")
def installed(tmp_path_factory) -> Installed:
    """The new venv reads its dependencies from this environment's site-packages through one
    ``.pth`` line (the packages are the same; only sleevelink itself is built and installed),
    so it takes seconds to install instead of minutes. A ``.pth`` line adds a folder to the path
    without running the ``.pth`` files inside it, so this environment's editable install of the
    checkout does not leak in (tests/test_installed.py checks where every package comes from)."""
    tmp = tmp_path_factory.mktemp("installed")
    venv, elsewhere, src = tmp / "venv", tmp / "elsewhere", tmp / "src"
    elsewhere.mkdir()
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(*NOT_SOURCE))
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    [site] = (venv / "lib").glob("python*/site-packages")
    (site / "zz_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = Installed(venv, site, elsewhere, env)
    pip = done.run(venv / "bin" / "python", "-m", "pip", "install", "-q", "--no-deps", src, timeout=600)
    assert pip.returncode == 0, pip.stderr[-3000:]
    return done


@pytest.fixture(scope="session")
def short_run(installed, tmp_path_factory):
    """The shortened field day, run once by the installed copy from the unrelated directory, as
    (completed process, report, out folder): real processes, real Zenoh, real physics. One run
    serves both test_demo.py (every step) and test_installed.py (it works installed)."""
    out = tmp_path_factory.mktemp("demo")
    done = installed.run(installed.venv / "bin" / "sleevelink", "demo", "--scenario", "field-day-short",
                         "--out", out, "--json", out / "report.json", timeout=600)
    report_file = out / "report.json"
    assert report_file.exists(), f"{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    return done, json.loads(report_file.read_text()), out
