"""The interpreter as a real process over Zenoh on loopback: gestures + imu in, robot commands out."""

import json
import os
import subprocess
import sys
import threading
import time

import pytest

from protocol.keys import Keys
from protocol.messages import GestureDecision, ImuSample, InterpreterState, decode, encode
from runtime.children import stop
from runtime.session import ZenohSettings, free_port

NS = f"itest{os.getpid()}"


@pytest.fixture
def interpreter():
    ep = f"tcp/127.0.0.1:{free_port()}"
    proc = subprocess.Popen(
        [sys.executable, "-m", "sleevelink.cli", "interpreter", "--id", "i1", "--sleeve", "s1",
         "--listen", ep, "--namespace", NS, "--log-level", "WARNING"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        yield ep
    finally:
        stop(proc)


def test_interpreter_process_turns_gestures_into_robot_commands(interpreter):
    keys = Keys(NS)
    session = ZenohSettings(connect=[interpreter]).open()
    got: list = []
    states: list = []
    lock = threading.Lock()

    def on_cmd(sample):
        with lock:
            got.append((str(sample.key_expr).split("/")[-2], decode(sample.payload.to_bytes())))

    subs = [session.declare_subscriber(keys.robot_cmd(r), on_cmd) for r in ("rover1", "arm1")]
    subs.append(session.declare_subscriber(
        keys.interpreter_state("i1"), lambda s: states.append(decode(s.payload.to_bytes(), InterpreterState))))
    gesture = session.declare_publisher(keys.sleeve_gesture("s1"), express=True)
    imu = session.declare_publisher(keys.sleeve_imu("s1"), express=True)
    try:
        deadline = time.time() + 30
        while not states and time.time() < deadline:  # state comes at >= 5 Hz once it is up
            time.sleep(0.05)
        assert states, "no interpreter state within 30 s"
        assert states[-1].command_set == "rover1" and states[-1].selected_robot == "rover1"

        def send(name, pitch, n, rho=2.0):
            for _ in range(n):
                t = time.time_ns()
                imu.put(encode(ImuSample(t_ns=t, forearm=(0.0, pitch, 0.0))))
                time.sleep(0.005)
                gesture.put(encode(GestureDecision(t_ns=t + 1, class_name=name, rho=rho,
                                                   rho_min=1.0, rho_max=3.0)))
                time.sleep(0.02)

        send("fist", 0.0, 5)                 # forward at eq. 1 speed 0.55 m/s
        send("rest", 0.0, 2)                 # explicit stop
        gesture.put(b"\x93not a decision")   # a bad payload is counted, not fatal
        send("fist", 80.0, 4)                # forearm vertical + fist: select the arm
        send("supination", 0.0, 4)           # scan, once
        deadline = time.time() + 10
        while len(got) < 8 and time.time() < deadline:
            time.sleep(0.05)
        time.sleep(0.3)
        with lock:
            cmds = [(r, c.ctype, c.name, dict(c.args)) for r, c in got]
        assert cmds == ([("rover1", "VJ", "drive", {"linear": pytest.approx(0.55), "angular": 0.0})] * 5
                        + [("rover1", "VJ", "stop", {}), ("rover1", "CTL", "release", {}),
                           ("arm1", "SP", "scan", {})])
        assert all(c.source == "i1" and c.ttl_ms == 500 for _r, c in got)

        replies = list(session.get(keys.status("interpreter", "i1"), timeout=5.0))
        status = json.loads(replies[0].ok.payload.to_string())
        assert status["command_set"] == "arm1" and status["selected_robot"] == "arm1"
        assert status["decode_errors"] == 1 and status["counts"]["decisions"] == 15
        assert status["last_command"]["name"] == "scan"
        assert status["decision_handling_us"]["n"] == 15  # each decision stepped and published in its callback
    finally:
        for s in subs:
            s.undeclare()
        session.close()
