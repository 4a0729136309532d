"""Replay over real Zenoh: same payloads in order, remap, timing, speed max, bad files."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
import zenoh

from fleet.replay import Remap, parse_speed
from protocol.messages import EmgBlock, GestureDecision, encode
from tests.conftest import wait_for
from tests.fleet.conftest import sleevelink
from tests.fleet.recordings import write_recording

T0 = 1_800_000_000_000_000_000


def stream(ns: str, n: int, span_s: float) -> list[tuple[str, bytes, int]]:
    rng = np.random.default_rng(3)
    out = []
    for i in range(n):
        t = T0 + int(i * span_s / n * 1e9)
        out.append((f"{ns}/sleeve/s1/emg",
                    encode(EmgBlock(seq=i + 1, t_ns=t, samples=rng.normal(size=(5, 16)).astype(np.float32))), t))
        if i % 4 == 0:
            out.append((f"{ns}/sleeve/s1/gesture",
                        encode(GestureDecision(seq=i // 4 + 1, t_ns=t, class_name="fist", confidence=0.9)), t))
    return out


class Collector:
    def __init__(self, agent, ns: str):
        self.got: list[tuple[str, bytes, float]] = []
        self.lock = threading.Lock()
        agent._decls.append(agent.session.declare_subscriber(f"{ns}/**", self._on))

    def _on(self, s: zenoh.Sample) -> None:
        with self.lock:
            self.got.append((str(s.key_expr), s.payload.to_bytes(), time.monotonic()))


def replay(net, path, *extra, timeout=60):
    return sleevelink("replay", path, "--id", "rp", "--namespace", net["ns"], "--connect", net["ep"],
                      "--wait-s", "3", *extra, timeout=timeout)


def test_replay_max_delivers_every_payload_in_order(net, test_agent, tmp_path):
    recorded = stream("sleevelink", 1500, 30.0)
    path = write_recording(tmp_path, recorded, "sleevelink")
    probe = test_agent(listen=True)
    sink = Collector(probe, net["ns"])
    r = replay(net, path, "--speed", "max")
    assert r.returncode == 0, r.stderr
    wait_for(lambda: len(sink.got) == len(recorded), 10)
    # the recorded namespace is replaced by the replay's
    assert [(k, d) for k, d, _ in sink.got] == [(k.replace("sleevelink/", net["ns"] + "/", 1), d)
                                               for k, d, _ in recorded]
    factor = float(r.stderr.strip().rsplit(", ", 1)[1].split("x")[0])
    assert factor >= 20.0, r.stderr  # 30 s of data well under 1.5 s


def test_remap_plays_one_sleeve_as_another_with_recorded_timing(net, test_agent, tmp_path):
    ns = net["ns"]
    recorded = stream(ns, 40, 1.0)
    path = write_recording(tmp_path, recorded, ns)
    probe = test_agent(listen=True)
    sink = Collector(probe, ns)
    r = replay(net, path, "--remap", "s1=s9", "--keys", f"{ns}/sleeve/*/gesture")
    assert r.returncode == 0, r.stderr
    gestures = [(k, d) for k, d, _ in recorded if k.endswith("gesture")]
    wait_for(lambda: len(sink.got) == len(gestures), 10)
    assert [k for k, _d, _t in sink.got] == [f"{ns}/sleeve/s9/gesture"] * len(gestures)
    assert [d for _k, d, _t in sink.got] == [d for _k, d in gestures]
    spread = sink.got[-1][2] - sink.got[0][2]
    assert 0.8 < spread < 1.6  # the recorded 0.9 s between first and last gesture


def test_remap_rules():
    m = Remap("rec", "live", ["s1=s2", "robot/arm1=robot/arm2"])
    assert m("rec/sleeve/s1/emg") == "live/sleeve/s2/emg"
    assert m("rec/robot/arm1/cmd") == "live/robot/arm2/cmd"
    assert m("rec/robot/arm10/cmd") == "live/robot/arm10/cmd"
    with pytest.raises(ValueError, match="OLD=NEW"):
        Remap("a", "b", ["s1"])
    assert parse_speed("max") is None and parse_speed("2") == 2.0
    with pytest.raises(ValueError, match="positive"):
        parse_speed("-1")


@pytest.mark.parametrize("cmd", [["replay"], ["viz"], ["record", "repair"]])
def test_bad_files_give_a_clear_error_and_non_zero_exit(cmd, tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not mcap at all" * 10)
    good = write_recording(tmp_path / "g", stream("sleevelink", 50, 1.0), "sleevelink")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(open(good, "rb").read()[:6])  # shorter than the magic
    out = ["-o", str(tmp_path / "out.x")] if cmd[0] != "replay" else []
    for bad, words in ((junk, "not an MCAP file"), (cut, "not an MCAP file"),
                       (tmp_path / "missing.mcap", "no such file")):
        r = sleevelink(*cmd, str(bad), *out)
        assert r.returncode == 2, (bad, r.stderr)
        assert f"{bad}: {words}" in r.stderr and "Traceback" not in r.stderr
    trunc = tmp_path / "trunc.mcap"
    trunc.write_bytes(open(good, "rb").read()[:-100])
    r = sleevelink(*cmd, str(trunc), *out)
    if cmd[0] == "record":
        # repair is for exactly this
        assert r.returncode == 0 and "63 messages" in r.stdout and "ends inside a record" in r.stdout, r.stderr
    else:
        assert r.returncode == 2 and "truncated MCAP file" in r.stderr and "Traceback" not in r.stderr


def test_loop_starts_again_until_stopped(procs, net, test_agent, tmp_path):
    import signal
    ns = net["ns"]
    recorded = stream(ns, 20, 0.2)
    path = write_recording(tmp_path, recorded, ns)
    probe = test_agent(listen=True)
    sink = Collector(probe, ns)
    rp = procs("replay", path, "--id", "rp", "--namespace", ns, "--connect", net["ep"], "--loop", "--speed", "4")
    wait_for(lambda: len(sink.got) >= 3 * len(recorded), 20)
    rp.signal(signal.SIGTERM)
    rc, _out, err = rp.wait()
    assert rc == 0, err
    first = [d for _k, d, _t in sink.got[:len(recorded)]]
    assert first == [d for _k, d, _t in recorded]
    assert [d for _k, d, _t in sink.got[len(recorded):2 * len(recorded)]] == first


def test_restamp_moves_source_times_and_keeps_the_rest():
    from fleet.replay import restamp
    from protocol.messages import RobotCommand, decode
    cmd = RobotCommand(seq=4, t_ns=T0, ctype="VJ", name="drive", args={"linear": 0.5, "angular": 0.0},
                       decision_t_ns=T0 - 5)
    out = decode(restamp(encode(cmd), 1000))
    assert (out.t_ns, out.decision_t_ns, out.seq, out.args) == (T0 + 1000, T0 - 5 + 1000, 4, cmd.args)
    assert restamp(b"\x01 raw", 1000) == b"\x01 raw"
