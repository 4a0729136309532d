"""`sleevelink send`: arguments checked before anything is sent; seq, TTL and source per command.
(A send that drives a robot over Zenoh is in tests/robot_agents/test_ros2_rover.py.)"""

from __future__ import annotations

import subprocess
import sys

import pytest

from sleevelink.send import Sender, SendError, parse_command_args
from tests.conftest import ROOT, free_port


def test_arguments_are_read_and_checked_by_their_specs():
    assert parse_command_args("VJ", "drive", ["--linear", "0.5", "--angular", "-0.2"]) == {
        "linear": 0.5, "angular": -0.2}
    assert parse_command_args("PG", "goal", ["--position=6,-1.5,0"]) == {"position": [6.0, -1.5, 0.0]}
    assert parse_command_args("SP", "home", []) == {}
    for tokens, why in ((["--linear", "0.5"], "--angular: missing"),
                        (["--linear", "9", "--angular", "0"], "out of range"),
                        (["--linear", "0.5", "--angular", "0", "--speed", "1"],
                         r"--speed: VJ drive takes no such argument \(it takes linear, angular, guard\)"),
                        (["0.5"], "expected --ARG VALUE")):
        with pytest.raises(SendError, match=why):
            parse_command_args("VJ", "drive", tokens)
    with pytest.raises(SendError, match="SP fly: no known robot kind takes it"):
        parse_command_args("SP", "fly", [])


def test_each_command_has_its_own_seq_stamp_and_ttl():
    s = Sender("rover1", "VJ", "drive", {"linear": 0.5, "angular": 0.0}, ttl_ms=250)
    a, b = s.next(1_000), s.next(2_000)
    assert (a.seq, b.seq) == (1, 2) and (a.t_ns, b.t_ns) == (1_000, 2_000)
    assert a.ttl_ms == 250 and a.source == b.source and a.source.startswith("send:")


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sleevelink.cli", "send", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)


def test_bad_command_lines_are_one_clear_line():
    r = run("rover1", "VJ", "drive", "--linear", "0.5", "--angular", "0", "--bogus", "1")
    # the last line: pybullet's C library prints its build time when the kinds' tables are read
    assert r.returncode == 2 and r.stderr.strip().splitlines()[-1] == (
        "sleevelink send: --bogus: VJ drive takes no such argument (it takes linear, angular, guard)")
    port = free_port()
    r = run("rover1", "SP", "stop", "--mode", "peer", "--listen", f"tcp/127.0.0.1:{port}",
            "--status-timeout", "0.3")
    last = r.stderr.strip().splitlines()[-1]
    assert r.returncode == 2 and "does not answer" in last and "Traceback" not in r.stderr
