"""A rover agent as its own process over real Zenoh on loopback: VJ moves it, the
deadman stops it, e-stop latches, bad payloads are counted, peers are mirrored,
and its status JSON is readable with zenoh-cli."""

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

from protocol.messages import Estop, RobotCommand, decode, encode
from runtime.session import free_port
from tests.conftest import wait_for
from tests.robot_agents.zenoh_helpers import KEYS, open_session, status

ROOT = Path(__file__).resolve().parents[2]
ZENOH_CLI = Path(sys.executable).with_name("zenoh")


def start_rover(rid: str, port: int, *extra: str) -> subprocess.Popen:
    argv = [sys.executable, "-m", "sleevelink.cli", "robot", "rover", "--id", rid,
            "--listen", f"tcp/127.0.0.1:{port}", "--log-level", "WARNING", *extra]
    return subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(5)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(5)


class Listener:
    """Latest states and all events of one robot."""

    def __init__(self, s: zenoh.Session, rid: str):
        self.lock = threading.Lock()
        self.states, self.events = [], []
        self._subs = [s.declare_subscriber(KEYS.robot_state(rid), self._on(self.states)),
                      s.declare_subscriber(KEYS.robot_event(rid), self._on(self.events))]

    def _on(self, into):
        def cb(sample):
            msg = decode(sample.payload.to_bytes())
            with self.lock:
                into.append((time.monotonic(), msg))
        return cb

    def state(self):
        with self.lock:
            return self.states[-1][1] if self.states else None

    def event_names(self):
        with self.lock:
            return [m.event for _, m in self.events]

    def event_time(self, name):
        with self.lock:
            return next((t for t, m in self.events if m.event == name), None)

    def event_after(self, name, t0):
        with self.lock:
            return next((m for t, m in self.events if m.event == name and t > t0), None)


@pytest.fixture
def rover1():
    port = free_port()
    proc = start_rover("rover1", port)
    s = open_session(port)
    try:
        status(s, "rover1")
        yield s, port, proc
    finally:
        s.close()
        stop(proc)


class Driver:
    def __init__(self, s: zenoh.Session, rid: str):
        self.pub = s.declare_publisher(KEYS.robot_cmd(rid), express=True)
        self.seq = 0

    def send(self, ctype="VJ", name="drive", **args):
        self.seq += 1
        t = time.time_ns()
        self.pub.put(encode(RobotCommand(seq=self.seq, t_ns=t, ctype=ctype, name=name, args=args,
                                         source="test", ttl_ms=500, decision_t_ns=t)))

    def hold(self, seconds: float, linear: float, until=None, timeout: float = 30.0):
        """Command at 25 Hz for ``seconds``, or (with ``until``) until it holds: a slow host
        then takes longer, not a different path."""
        t0 = time.monotonic()
        end = t0 + seconds
        while (time.monotonic() < end) if until is None else not until():
            assert time.monotonic() - t0 < timeout, "the rover never got there"
            self.send(linear=linear, angular=0.0)
            time.sleep(0.04)


def test_vj_moves_the_rover_then_the_deadman_stops_it(rover1):
    s, _, _ = rover1
    lis = Listener(s, "rover1")
    wait_for(lis.state, what="a state")
    x0 = lis.state().pose[0]
    drv = Driver(s, "rover1")
    drv.hold(0.0, 0.4, until=lambda: lis.state().pose[0] > x0 + 0.2)
    t_last = time.monotonic()
    dead = wait_for(lambda: lis.event_after("deadman", t_last), 10.0, "the deadman event")
    # on the rover's own clock, at any speed of the host: the first step that found the last
    # command older than 300 ms stopped it (the step before still found it fresh)
    assert 300 < dead.data["age_ms"] <= 300 + dead.data["step_ms"], dead.data
    st = wait_for(lambda: (st := lis.state()).mode == "stopped" and abs(st.velocity[0]) < 0.02 and st,
                  10.0, "the rover at rest")
    assert st.t_ns > dead.t_ns
    info = status(s, "rover1")
    assert info["counters"]["deadman_trips"] >= 1 and info["counters"]["applied"] >= 5
    # publish -> applied over loopback is a measurement (`sleevelink bench`), not a bar here
    lat = info["latency_ms"]
    assert 0 < lat["n"] <= info["counters"]["applied"] and 0 < lat["p50"] <= lat["p99"]
    assert info["robot_kind"] == "rover" and info["deadman"]["deadman_ms"] == 300
    # the state timer never runs faster than asked (30 Hz); on a starved host it may run slower
    with lis.lock:
        stamps = [m.t_ns for _, m in lis.states]
    assert len(stamps) >= 2 and (len(stamps) - 1) / ((stamps[-1] - stamps[0]) / 1e9) <= 40
    assert info["dropped_by_key"] == {} and "physics_steps_dropped" in info


def test_estop_latches_over_zenoh_and_bad_payloads_are_counted(rover1):
    s, _, _ = rover1
    lis = Listener(s, "rover1")
    drv = Driver(s, "rover1")
    drv.hold(0.5, 0.4)
    estop = s.declare_publisher(KEYS.estop())
    estop.put(encode(Estop(t_ns=time.time_ns(), engaged=True, source="test", reason="drill")))
    wait_for(lambda: "estop" in lis.event_names(), 10.0, "the estop event")
    drv.hold(0.5, 0.4)                                  # ignored while latched
    st = wait_for(lambda: lis.state() if lis.state().estop else None, 10.0, "estop in state")
    assert abs(st.velocity[0]) < 0.05 and st.mode == "estop"
    s.put(KEYS.robot_cmd("rover1"), b"\x93not a command")
    info = wait_for(lambda: (lambda i: i if i["decode_errors"] else None)(status(s, "rover1")), 10.0,
                    "the bad payload counted")
    assert info["estop"] is True and info["counters"]["estop_blocked"] > 5
    assert info["decode_errors"] == 1 and info["handler_errors"] == 0
    estop.put(encode(Estop(t_ns=time.time_ns(), engaged=False, source="test")))
    wait_for(lambda: "estop_cleared" in lis.event_names(), 10.0, "estop_cleared")
    x = lis.state().pose[0]
    drv.hold(0.0, 0.4, until=lambda: lis.state().pose[0] > x + 0.1)   # it obeys again


def test_a_second_rover_is_mirrored_and_status_reads_with_zenoh_cli(rover1):
    s, port1, _ = rover1
    port2 = free_port()
    proc2 = start_rover("rover2", port2, "--connect", f"tcp/127.0.0.1:{port1}")
    try:
        wait_for(lambda: "rover2" in status(s, "rover1")["peers"], 60.0, "rover1 mirroring rover2")
        assert ZENOH_CLI.exists(), f"zenoh-cli (a test dependency in pyproject.toml) is missing at {ZENOH_CLI}"
        out = subprocess.run([str(ZENOH_CLI), "--mode", "peer", "--connect", f"tcp/127.0.0.1:{port1}",
                              "--cfg", "scouting/multicast/enabled:false",
                              "get", "-s", KEYS.status("robot", "rover1"), "--decoder", "text"],
                             capture_output=True, text=True, timeout=60)
        line = next(ln for ln in out.stdout.splitlines() if "robot_kind" in ln)
        info = json.loads(line[line.index("{"):])
        assert info["robot_kind"] == "rover" and "latency_ms" in info and "rover2" in info["peers"]
    finally:
        stop(proc2)


def test_a_bad_world_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "w.yaml"
    bad.write_text("boxes:\n  - {id: a, center: [1, 2], size: [1, 1, 1]}\n")
    out = subprocess.run([sys.executable, "-m", "sleevelink.cli", "robot", "rover", "--id", "r",
                          "--world", str(bad)], cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert out.returncode == 2
    assert "w.yaml:2: boxes[0].center: expected 3 items" in out.stderr and "Traceback" not in out.stderr


def test_realtime_factor_runs_the_world_faster():
    """--realtime-factor 5 runs five simulated seconds per wall second where the host can,
    never faster; the yardstick is the same world stepped bare in this test, now."""
    port = free_port()
    proc = start_rover("fast", port, "--realtime-factor", "5", "--state-hz", "25")
    s = open_session(port)
    try:
        status(s, "fast")
        time.sleep(1.5)
        info = status(s, "fast")
        bare = bare_rover_factor(2.0)
        assert info["realtime_factor_target"] == 5.0
        assert 0 < info["realtime_factor_achieved"] <= 5.0 * 1.1, info["realtime_factor_achieved"]
        # a backlog is dropped, not queued, so the agent keeps up with what the host gives it
        assert info["realtime_factor_achieved"] >= 0.3 * min(5.0, bare), (info["realtime_factor_achieved"], bare)
    finally:
        s.close()
        stop(proc)


def bare_rover_factor(sim_seconds: float) -> float:
    """Simulated seconds per wall second of the rover's own world and core, stepped here."""
    from robot_agents.bench import flat_out
    return flat_out("rover", "bare", sim_seconds)[0]
