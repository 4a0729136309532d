"""Shared helpers for fleet tests: free ports, agent subprocesses, a test agent on Zenoh."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import zenoh

from runtime.agent import Agent
from runtime.session import (
    ZenohSettings,
    free_port,  # noqa: F401 (the fixtures' tests import it from here)
)
from tests.conftest import matched_publisher, wait_for

ROOT = Path(__file__).resolve().parents[2]
RERUN = str(Path(sys.executable).parent / "rerun")


class Proc:
    """A `sleevelink` subprocess, terminated (then killed) at teardown."""

    def __init__(self, args: list[str], cwd: str | None = None):
        self.args = args
        self.p = subprocess.Popen([sys.executable, "-m", "sleevelink.cli", *args], cwd=cwd or str(ROOT),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def signal(self, sig: int) -> None:
        self.p.send_signal(sig)

    def wait(self, timeout: float = 30.0) -> tuple[int, str, str]:
        out, err = self.p.communicate(timeout=timeout)
        return self.p.returncode, out, err

    def stop(self) -> None:
        if self.p.poll() is None:
            self.p.terminate()
            try:
                self.p.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.communicate()


@pytest.fixture
def procs():
    started: list[Proc] = []

    def start(*args: str) -> Proc:
        p = Proc(list(args))
        started.append(p)
        return p

    yield start
    for p in started:
        p.stop()


@pytest.fixture
def net():
    """A namespace and a port nobody else uses; the first agent listens, the rest connect."""
    port = free_port()
    return {"ns": f"t{port}", "ep": f"tcp/127.0.0.1:{port}"}


@pytest.fixture
def test_agent(net):
    """An agent of kind 'test' in the test process, connected to the listening agent."""
    agents: list[Agent] = []

    def make(aid: str = "probe", listen: bool = False) -> Agent:
        where = {"listen": [net["ep"]]} if listen else {"connect": [net["ep"]]}
        a = Agent("test", aid, ZenohSettings(**where).validate(), namespace=net["ns"]).open()
        agents.append(a)
        return a

    yield make
    for a in agents:
        a.close()


def query_status(agent: Agent, kind: str, aid: str, timeout: float = 2.0) -> dict | None:
    for reply in agent.session.get(agent.keys.status(kind, aid), timeout=timeout):
        if reply.ok is not None:
            return json.loads(reply.ok.payload.to_string())
    return None


def wait_status(agent: Agent, kind: str, aid: str, pred, timeout: float = 15.0) -> dict:
    def check():
        st = query_status(agent, kind, aid, timeout=1.0)
        return st if st is not None and pred(st) else None
    return wait_for(check, timeout, interval=0.1)


def blocking_publisher(agent: Agent, key: str):
    return matched_publisher(agent.session, key, congestion_control=zenoh.CongestionControl.BLOCK)


def sleevelink(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """Run one `sleevelink` command to completion."""
    return subprocess.run([sys.executable, "-m", "sleevelink.cli", *args], cwd=str(ROOT),
                          capture_output=True, text=True, timeout=timeout)


def mcap_files(d) -> list[str]:
    return sorted(str(p) for p in Path(d).glob("*.mcap"))


_RERUN_CONFIG: list[str] = []


def rerun_env() -> dict[str, str]:
    """The environment for the rerun CLI with analytics off the way rerun documents it
    (`rerun analytics disable`), in a config directory of the tests' own
    (XDG_CONFIG_HOME) so the user's rerun configuration is never touched."""
    if not _RERUN_CONFIG:
        import tempfile
        _RERUN_CONFIG.append(tempfile.mkdtemp(prefix="sleevelink-rerun-config-"))
    env = dict(os.environ, XDG_CONFIG_HOME=_RERUN_CONFIG[0])
    if not (Path(_RERUN_CONFIG[0]) / "rerun" / "analytics.json").exists():
        subprocess.run([RERUN, "analytics", "disable"], capture_output=True, timeout=60, env=env, check=True)
    return env


def rerun_mcap(cmd: str, path: str) -> subprocess.CompletedProcess:
    return subprocess.run([RERUN, "mcap", cmd, path], capture_output=True, text=True, timeout=60,
                          env=rerun_env())


__all__ = ["signal"]
