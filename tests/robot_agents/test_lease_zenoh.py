"""One operator per robot, over real Zenoh across processes: two interpreters, one rover.

i1 drives rover1 and holds its lease; i2 selects the same robot and is refused (a
lease_refused event, and a cue on its own operator's feedback key) while i1 holds it;
i2 gets the robot once i1's sleeve goes silent and the lease expires; i1 takes it back
only by an explicit take-over pose, which the rover logs and announces; an e-stop from
the operator of the interpreter without the lease (`sleevelink estop`, its own process)
stops the rover all the same.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import zenoh

from protocol.keys import Keys
from protocol.messages import Feedback, GestureDecision, ImuSample, decode, encode
from tests.conftest import wait_for

ROOT = Path(__file__).resolve().parents[2]
NS = f"lease{os.getpid()}"
KEYS = Keys(NS)
LEASE_MS = 1500
TAKE_OVER = """    lease:
      take_over: {gesture: tripod, pitch_at_or_below: -60}
"""


def free_ports(n: int) -> list[int]:
    import socket
    socks = [socket.socket() for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def start(argv: list[str], port: int, connect: list[int]) -> subprocess.Popen:
    full = [sys.executable, "-m", "sleevelink.cli", *argv, "--namespace", NS, "--listen", f"tcp/127.0.0.1:{port}",
            *[a for p in connect for a in ("--connect", f"tcp/127.0.0.1:{p}")], "--log-level", "INFO"]
    return subprocess.Popen(full, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})


def stop(proc: subprocess.Popen) -> str:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        _out, err = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        _out, err = proc.communicate(timeout=5)
    return err or ""


def status(s: zenoh.Session, kind: str, aid: str) -> dict | None:
    for r in s.get(KEYS.status(kind, aid), timeout=2.0):
        if r.ok is not None:
            return json.loads(r.ok.payload.to_bytes())
    return None


class Sleeve:
    """A scripted sleeve: gesture decisions and arm angles at 20 Hz for one interpreter."""

    def __init__(self, s: zenoh.Session, sid: str):
        self.gesture = s.declare_publisher(KEYS.sleeve_gesture(sid), express=True)
        self.imu = s.declare_publisher(KEYS.sleeve_imu(sid), express=True)
        self.cues: list[Feedback] = []
        self._sub = s.declare_subscriber(KEYS.sleeve_feedback(sid),
                                         lambda m: self.cues.append(decode(m.payload.to_bytes(), Feedback)))

    def hold(self, gesture: str, seconds: float, pitch: float = 0.0) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            t = time.time_ns()
            self.imu.put(encode(ImuSample(t_ns=t, forearm=(0.0, pitch, 0.0))))
            self.gesture.put(encode(GestureDecision(t_ns=t + 1, class_name=gesture, rho=2.0, rho_min=1.0,
                                                    rho_max=3.0, rho_norm=0.5)))
            time.sleep(0.05)


@pytest.mark.slow
def test_two_interpreters_one_rover_lease_refusal_expiry_take_over_and_estop(tmp_path):
    cfg = tmp_path / "sets.yaml"
    text = (ROOT / "interpreter" / "command_sets" / "biosleeve16.yaml").read_text()
    cfg.write_text(text.replace("  rover1:\n    robot: rover1\n", "  rover1:\n    robot: rover1\n" + TAKE_OVER, 1))
    p_robot, p_i1, p_i2 = free_ports(3)
    procs = {"rover1": start(["robot", "rover", "--id", "rover1", "--lease-ms", str(LEASE_MS)], p_robot, []),
             "i1": start(["interpreter", "--id", "i1", "--sleeve", "s1", "--command-sets", str(cfg)], p_i1, [p_robot]),
             "i2": start(["interpreter", "--id", "i2", "--sleeve", "s2", "--command-sets", str(cfg)], p_i2,
                         [p_robot, p_i1])}
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{p}" for p in (p_robot, p_i1, p_i2)]))
    conf.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
    conf.insert_json5("scouting/multicast/enabled", "false")
    s = zenoh.open(conf)
    events: list = []
    lock = threading.Lock()

    def on_event(m):
        with lock:
            events.append(decode(m.payload.to_bytes()))

    sub = s.declare_subscriber(KEYS.robot_event("rover1"), on_event)
    logs = {}
    try:
        for kind, aid in (("robot", "rover1"), ("interpreter", "i1"), ("interpreter", "i2")):
            wait_for(lambda k=kind, a=aid: status(s, k, a), 60, f"{aid} status")
        s1, s2 = Sleeve(s, "s1"), Sleeve(s, "s2")

        def lease():
            return status(s, "robot", "rover1")["lease"]

        def names():
            with lock:
                return [(e.event, e.data.get("holder"), e.data.get("refused")) for e in events]

        # i1 drives: it gets the lease
        s1.hold("fist", 0.8)
        assert wait_for(lambda: lease()["holder"] == "i1", 10, "i1 holds the lease")
        # i2 selects the same robot while i1 keeps driving: refused, cued, nothing applied from it
        t = threading.Thread(target=s1.hold, args=("fist", 2.0))
        t.start()
        s2.hold("fist", 1.0)
        t.join()
        wait_for(lambda: ("lease_refused", "i1", "i2") in names(), 10, "a refusal of i2")
        wait_for(lambda: any("leased by i1" in c.text and c.cue == "vibration" for c in s2.cues), 10, "i2's cue")
        assert not any("leased by" in c.text for c in s1.cues)
        assert status(s, "interpreter", "i2")["leases"] == {"rover1": "refused: leased by i1"}
        st = status(s, "robot", "rover1")
        assert st["lease"]["holder"] == "i1" and st["counters"]["lease_refused"] > 0
        # i1's sleeve goes silent: no renewal, the lease expires, and i2 gets the robot
        wait_for(lambda: lease()["holder"] == "", 10, "the lease to expire")
        s2.hold("fist", 0.8)
        assert wait_for(lambda: lease()["holder"] == "i2", 10, "i2 holds the lease")
        wait_for(lambda: status(s, "interpreter", "i2")["leases"].get("rover1") == "held", 10, "i2 sees it held")
        # i1 takes the robot back only explicitly: the take-over pose
        t = threading.Thread(target=s2.hold, args=("fist", 1.5))
        t.start()
        s1.hold("tripod", 0.5, pitch=-70.0)
        s1.hold("fist", 0.5)
        t.join()
        wait_for(lambda: ("lease_taken_over", "i1", None) in names(), 10, "a take-over event")
        assert lease()["holder"] == "i1" and lease()["takeovers"] == 1
        wait_for(lambda: any("taken over by i1" in c.text for c in s2.cues), 10, "i2 told of the take-over")
        # the operator of i2, without the lease, e-stops the robot i1 is driving
        t = threading.Thread(target=s1.hold, args=("fist", 2.0))
        t.start()
        time.sleep(0.8)
        wait_for(lambda: status(s, "robot", "rover1")["mode"] == "vj", 5, "rover driving")
        out = subprocess.run([sys.executable, "-m", "sleevelink.cli", "estop", "--namespace", NS, "--mode", "peer",
                              "--connect", f"tcp/127.0.0.1:{p_robot}", "--source", "i2", "--reason", "lease test"],
                             cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert out.returncode == 0, out.stderr
        t.join()
        wait_for(lambda: status(s, "robot", "rover1")["estop"], 10, "e-stop latched")
        s1.hold("fist", 0.6)  # the holder keeps driving: held back, the rover stays stopped
        st = status(s, "robot", "rover1")
        assert st["counters"]["estop_blocked"] > 0
        assert st["mode"] == "estop", st["mode"]
        with lock:
            assert any(e.event == "estop" and e.data.get("source") == "i2" for e in events)
    finally:
        sub.undeclare()
        s.close()
        for name, p in procs.items():
            logs[name] = stop(p)
    assert "lease_taken_over: i1 took over from i2" in logs["rover1"], logs["rover1"][-2000:]
