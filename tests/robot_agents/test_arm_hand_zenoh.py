"""The arm and hand agents as separate processes over real Zenoh on loopback."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time

import pytest
import zenoh

from protocol.messages import Perception, RobotCommand, RobotState, decode, encode
from runtime.children import stop
from runtime.session import free_port
from tests.robot_agents.zenoh_helpers import KEYS, open_session, status


def start_agent(kind: str, rid: str, port: int, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "sleevelink.cli", "robot", kind, "--id", rid,
           "--listen", f"tcp/127.0.0.1:{port}", "--log-level", "WARNING", *extra]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})


def command(s: zenoh.Session, rid: str, seq: int, ctype: str, name: str, **args) -> None:
    now = time.time_ns()
    s.put(KEYS.robot_cmd(rid), encode(RobotCommand(seq=seq, t_ns=now, ctype=ctype, name=name, args=args,
                                                   ttl_ms=2000, source="test", decision_t_ns=now)))


@pytest.fixture
def arm_agent():
    port = free_port()
    proc = start_agent("arm", "arm-z", port, "--realtime-factor", "3")
    yield port
    stop(proc)


def test_arm_scan_over_zenoh_publishes_perception_and_status(arm_agent):
    s = open_session(arm_agent)
    got: list[Perception] = []
    seen = threading.Event()

    def on_perception(sample):
        got.append(decode(sample.payload.to_bytes(), Perception))
        seen.set()

    sub = s.declare_subscriber(KEYS.robot_perception("arm-z"), on_perception)
    try:
        assert status(s, "arm-z")["robot_kind"] == "arm"
        command(s, "arm-z", 1, "SP", "scan")
        assert seen.wait(10), "no perception after SP scan"
        assert sorted(o["id"] for o in got[0].objects) == ["block", "can", "cube"]
        st = status(s, "arm-z")
        assert st["camera_renders"] >= 1 and st["counters"]["applied"] == 1
        assert st["perceived"] == ["block", "can", "cube"]
        assert st["latency_ms"]["n"] == 1
    finally:
        sub.undeclare()
        s.close()


@pytest.fixture
def hand_agent():
    port = free_port()
    proc = start_agent("hand", "hand-z", port)
    yield port
    stop(proc)


def test_hand_over_zenoh_closes_fingers_and_status_reads_with_zenoh_cli(hand_agent):
    s = open_session(hand_agent)
    states: list[RobotState] = []
    sub = s.declare_subscriber(KEYS.robot_state("hand-z"),
                               lambda smp: states.append(decode(smp.payload.to_bytes(), RobotState)))
    try:
        status(s, "hand-z")
        for seq in range(1, 21):  # a held gesture: 1 s of "close finger 1"
            command(s, "hand-z", seq, "MM", "fingers", closure=[1.0, 0.0, 0.0, 0.0])
            time.sleep(0.05)
        last = states[-1]
        assert last.kind == "hand" and last.joints[0] > 0.9 and max(last.joints[1:]) < 0.05
    finally:
        sub.undeclare()
        s.close()
    cli = os.path.join(os.path.dirname(sys.executable), "zenoh")
    out = subprocess.run([cli, "--mode", "peer", "--connect", f"tcp/127.0.0.1:{hand_agent}",
                          "--cfg", "scouting/multicast/enabled:false", "get", "--decoder", "text",
                          "--selector", KEYS.status("robot", "hand-z")],
                         capture_output=True, text=True, timeout=20)
    line = next(ln for ln in out.stdout.splitlines() if ln.strip().startswith("{"))
    st = json.loads(line[line.index("{"):])
    assert st["robot_kind"] == "hand" and st["counters"]["applied"] == 20
