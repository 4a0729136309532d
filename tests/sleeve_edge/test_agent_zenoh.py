"""The sleeve agent as its own process over real Zenoh on loopback."""

import json
import time

import numpy as np
import pytest

from protocol.keys import Keys
from protocol.messages import EmgBlock, GestureDecision, ImuSample, decode, encode
from protocol.vocabulary import load_vocabulary
from sleeve_edge.filters import StreamingFilter
from sleeve_edge.settings import DEFAULTS
from tests.conftest import endpoint, free_port, open_client, put_when_subscribed, wait_for

SCRIPT = """
vocabulary: biosleeve16
calibration: {seconds_per_gesture: 2, gestures: [rest, fist, point], force: [0.4, 1.0]}
timeline:
  - {gesture: rest, duration_s: 1.0, force: 0.5, forearm: [0, 0, 0]}
  - {gesture: fist, duration_s: 1.5, force: 0.8, forearm: [0, -30, 20]}
  - {gesture: point, duration_s: 1.5, force: [0.5, 0.9]}
"""
K = Keys()


def collect(session, key, seconds):
    got = []
    sub = session.declare_subscriber(key, lambda s: got.append(s.payload.to_bytes()))
    time.sleep(seconds)
    sub.undeclare()
    return got


def collect_n(session, key, n, timeout=60.0):
    """The first n samples on key: a slow host takes longer, it does not get fewer."""
    got = []
    sub = session.declare_subscriber(key, lambda s: got.append(s.payload.to_bytes()))
    wait_for(lambda: len(got) >= n, timeout=timeout, what=f"{n} samples on {key}")
    sub.undeclare()
    return got[:n]


def pair(sample):
    """A batch keyed by its first sample's time."""
    m = decode(sample.payload.to_bytes(), EmgBlock)
    return m.t_ns, m


def status(session, kind, aid):
    replies = list(session.get(K.status(kind, aid), timeout=5.0))
    return json.loads(replies[0].ok.payload.to_bytes())


@pytest.fixture
def sim_agent(procs, tmp_path):
    script = tmp_path / "op.yaml"
    script.write_text(SCRIPT)
    port = free_port()
    p = procs.sleevelink("sleeve", "--id", "s1", "--source", "sim", "--script", str(script),
                         "--model-dir", str(tmp_path / "models"), "--listen", endpoint(port), "--emg-every", "5")
    session = open_client(port)
    wait_for(lambda: p.poll() is not None or
             status(session, "sleeve", "s1").get("calibration") == "from script", timeout=120, what="calibrated")
    assert p.poll() is None
    yield p, session, tmp_path
    session.close()


def test_publishes_decisions_imu_and_batched_emg(sim_agent):
    p, session, tmp_path = sim_agent
    got = collect_n(session, K.sleeve_gesture("s1"), 60)
    decisions = [decode(b, GestureDecision) for b in got]
    names = load_vocabulary("biosleeve16").names
    ts = [d.t_ns for d in decisions]
    assert all(b > a for a, b in zip(ts, ts[1:]))
    assert np.median(np.diff(ts)) == pytest.approx(25e6, rel=0.05)  # one decision per 25 ms step
    assert ts[-1] <= time.time_ns()  # sample-clock stamps paced to the wall clock: never ahead of it
    labelled = [d for d in decisions if d.label >= 0]
    assert all(d.class_name in names and d.model_id.startswith("s1-") for d in decisions)
    assert np.mean([d.class_index == d.label for d in labelled]) > 0.8
    imu = [decode(b, ImuSample) for b in collect_n(session, K.sleeve_imu("s1"), 30)]
    assert np.median(np.diff([m.t_ns for m in imu])) == pytest.approx(10e6, rel=0.05)  # 100 Hz
    emg = [decode(b, EmgBlock) for b in collect_n(session, K.sleeve_emg("s1"), 10)]
    assert emg[0].samples.shape == (25, 16)  # five 5 ms blocks per message, none dropped
    assert all(np.diff([m.t_ns for m in emg]) == 25_000_000)  # back to back on the sample clock
    # the same samples through the sleeve's filter, batch for batch (what seed 001's grasp reads)
    raw, filt = {}, {}
    raw_sub = session.declare_subscriber(K.sleeve_emg("s1"), lambda s: raw.setdefault(*pair(s)))
    filt_sub = session.declare_subscriber(K.sleeve_emg_filtered("s1"), lambda s: filt.setdefault(*pair(s)))
    wait_for(lambda: len(set(raw) & set(filt)) >= 80, timeout=60, what="raw and filtered batches")
    raw_sub.undeclare()
    filt_sub.undeclare()
    both = sorted(set(raw) & set(filt))
    assert all(np.diff(both) == 25_000_000)  # none lost: one run of the stream
    x, y = (np.concatenate([d[t].samples for t in both]) for d in (raw, filt))
    assert x.shape == y.shape and not np.allclose(x, y)
    # it is the sleeve's filter: the raw run filtered here from silence agrees once the filter has
    # forgotten where it started (the 50 Hz notch, Q 30, decays in about 0.2 s; compare the second second)
    ours = StreamingFilter(1000.0, x.shape[1], DEFAULTS.filter)(x)
    late = slice(len(x) // 2, None)
    assert np.abs(ours[late] - y[late]).max() < 0.02 * y[late].std()
    # the high-pass takes the offset out: what is left is within the noise of a mean of y.size samples
    assert abs(y.mean()) < 0.1 * np.abs(x.mean(axis=0)).max() + 4 * y.std() / np.sqrt(y.size)
    st = status(session, "sleeve", "s1")
    assert st["model_id"] and st["decisions"] > 0 and st["sample_rate_hz"] > 500
    assert (tmp_path / "models" / "s1.npz").exists() and (tmp_path / "models" / "s1.json").exists()


def test_bad_payload_and_calibration_over_zenoh(sim_agent):
    p, session, _ = sim_agent
    put_when_subscribed(session, K.sleeve_feedback("s1"), b"\xff\x00 not msgpack",
                        b"\x81\xa1v\x01")  # the second a map without type
    # a bad calibration request gets a clear error, not a crash
    bad = list(session.get(K.sleeve_calibration("s1"), payload=json.dumps({"action": "record", "gesture": "wave"}),
                           timeout=30.0))  # a hang guard: a loaded machine answers late, not never
    assert "not one of" in json.loads(bad[0].ok.payload.to_bytes())["error"]
    wait_for(lambda: status(session, "sleeve", "s1")["decode_errors"] >= 2, timeout=60, what="decode errors")
    # the bad payloads did not stop it: it runs on (on a busy host "running" may come a moment later)
    wait_for(lambda: status(session, "sleeve", "s1")["state"] == "running", timeout=60, what="running")
    assert p.poll() is None

    def ask(**req):
        r = list(session.get(K.sleeve_calibration("s1"), payload=json.dumps(req), timeout=30.0))
        return json.loads(r[0].ok.payload.to_bytes())

    assert ask(action="start")["ok"]
    for g in ("rest", "fist"):
        assert ask(action="record", gesture=g, seconds=1.5)["ok"]
        wait_for(lambda: not ask(action="status")["recording"], timeout=10, what=f"recording {g}")
    reports = []
    sub = session.declare_subscriber(K.sleeve_calibration_report("s1"), lambda s: reports.append(json.loads(s.payload.to_bytes())))
    rep = ask(action="train")
    assert rep["ok"] and rep["report"]["classes"] == ["rest", "fist"]
    assert rep["report"]["cv_accuracy"] > 0.9
    # each gesture's EMG levels per channel (protocol.emg_levels): the grasp's calibration
    levels = rep["report"]["emg_levels"]
    assert set(levels) == {"rest", "fist"} and len(levels["fist"]) == 16
    assert max(levels["fist"]) > 2 * max(levels["rest"])
    # put on the report key for whoever listens, and asked for by one who comes later
    wait_for(lambda: reports, timeout=30, what="the calibration report")
    sub.undeclare()
    assert reports[-1]["model_id"] == rep["model_id"] and reports[-1]["emg_levels"] == levels
    assert ask(action="report")["report"]["model_id"] == rep["model_id"]
    assert status(session, "sleeve", "s1")["calibration"] == "operator"
    # drive the simulated operator live: the new two-class model sees the fist
    assert ask(action="perform", gesture="fist", seconds=2.0)["ok"]
    time.sleep(0.6)
    live = [decode(b, GestureDecision) for b in collect_n(session, K.sleeve_gesture("s1"), 20)]
    assert live and {d.class_name for d in live} <= {"rest", "fist"}
    assert np.mean([d.class_name == "fist" for d in live]) > 0.9


def test_mcap_replay_survives_bad_messages(procs, tmp_path):
    from mcap.writer import Writer

    from sleeve_edge import model_store
    from sleeve_edge.calibration import calibrate
    from sleeve_edge.settings import DEFAULTS
    from sleeve_edge.sources.script import ScriptSegment
    from sleeve_edge.sources.sim import SimSleeve

    names = load_vocabulary("biosleeve16").names
    sim = SimSleeve(16)
    z = (0.0,) * 3
    segs = [ScriptSegment(g, 2.0, (0.5, 1.0), z, z) for g in (0, 1, 0, 1)]
    sim.play(segs)
    raw = [sim.read(2000)[0] for _ in segs]
    model = calibrate([(raw[0], 0), (raw[1], 1)], 1000.0, names, DEFAULTS, "m-test")
    model_store.save(model, tmp_path / "models" / "r1")
    rec = tmp_path / "rec.mcap"
    with open(rec, "wb") as f:
        w = Writer(f)
        w.start()
        ch = {k: w.register_channel(topic=K.sleeve_emg("s9") if k == "emg" else K.sleeve_imu("s9"),
                                    message_encoding="msgpack", schema_id=0) for k in ("emg", "imu")}
        t0 = 10**18
        x = np.concatenate(raw[2:])
        for i in range(0, len(x), 20):
            t = t0 + i * 10**6
            w.add_message(ch["emg"], log_time=t, publish_time=t, data=encode(
                EmgBlock(seq=i // 20 + 1, t_ns=t, fs=1000.0, samples=x[i:i + 20], label=1 if i >= 2000 else 0)))
            if i % 200 == 0:
                bad_pitch = ImuSample(t_ns=t, forearm=(0.0, 120.0, 0.0))  # out of range: must be dropped
                w.add_message(ch["imu"], log_time=t, publish_time=t, data=encode(bad_pitch))
                w.add_message(ch["imu"], log_time=t, publish_time=t, data=b"garbage")
                w.add_message(ch["imu"], log_time=t, publish_time=t, data=encode(ImuSample(t_ns=t)))
        w.finish()
    port = free_port()
    p = procs.sleevelink("sleeve", "--id", "r1", "--source", f"mcap:{rec}", "--model-dir", str(tmp_path / "models"),
                         "--listen", endpoint(port), "--emg-every", "0")
    session = open_client(port)
    got = collect_n(session, K.sleeve_gesture("r1"), 41)
    decisions = [decode(b, GestureDecision) for b in got]
    assert p.poll() is None
    # the recording's own clock: window ends are its sample times (t0 + k ms)
    assert all((d.t_ns - t0) % 10**6 == 0 for d in decisions)
    good = [d for d in decisions if (d.t_ns - t0) % (4 * 10**9) > 500 * 10**6]
    assert np.mean([d.class_index == d.label for d in good]) > 0.9
    st = status(session, "sleeve", "r1")
    assert st["drops"]["source"] >= 2  # each bad imu message is counted and skipped
    assert "out of range" in st["last_error"] or "not msgpack" in st["last_error"]
    assert st["calibration"] == "loaded" and st["model_id"] == "m-test"
    assert not collect(session, K.sleeve_emg("r1"), 0.3)  # emg switched off
    session.close()


def test_calibrate_cli_against_the_running_sleeve(sim_agent, procs, tmp_path):
    p, session, _ = sim_agent
    port = int(p.args[p.args.index("--listen") + 1].rsplit(":", 1)[1])
    png = tmp_path / "conf.png"
    cli = procs.sleevelink("calibrate", "--sleeve", "s1", "--connect", endpoint(port), "--seconds", "1.5",
                           "--gestures", "rest,fist,point", "--png", str(png), "--json", str(tmp_path / "rep.json"))
    out, _ = cli.communicate(timeout=60)
    assert cli.returncode == 0, out
    assert "cross-validated accuracy" in out and "confusion matrix" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rep = json.loads((tmp_path / "rep.json").read_text())["report"]
    assert rep["classes"] == ["rest", "fist", "point"] and len(rep["confusion"]) == 3
    # each 3 s countdown was recorded as rest too: the rests between gestures
    [reply] = session.get(K.sleeve_calibration("s1"), payload=json.dumps({"action": "status"}), timeout=10.0)
    recorded = json.loads(reply.ok.payload.to_bytes())["recorded"]
    assert recorded == ["rest", "rest", "rest", "fist", "rest", "point"], recorded
    bad = procs.sleevelink("calibrate", "--sleeve", "s1", "--connect", endpoint(port), "--gestures", "wave")
    out, _ = bad.communicate(timeout=30)
    assert bad.returncode == 2 and "not one of" in out


def test_dataset_source_calibrates_on_its_training_split(procs, tmp_path):
    from tests.sleeve_edge.test_loaders import SAMPLE

    port = free_port()
    p = procs.sleevelink("sleeve", "--id", "d1", "--source", f"dataset:{SAMPLE / '_readings_right_hand' / '12345-1'}",
                         "--model-dir", str(tmp_path), "--listen", endpoint(port), "--speed", "20")
    session = open_client(port)
    st = wait_for(lambda: (s := status(session, "sleeve", "d1")).get("decisions", 0) > 0 and s, timeout=120,
                  what="decisions")
    assert st["calibration"] == "from dataset training split" and st["fs"] == 200.0 and st["channels"] == 8
    got = [decode(b, GestureDecision) for b in collect_n(session, K.sleeve_gesture("d1"), 10)]
    assert got and {d.class_name for d in got} <= {"rest", "wrist_flexion", "fist"}
    assert p.poll() is None
    session.close()


def test_vibration_cues_reach_a_motor_driver_as_lines(procs, tmp_path):
    """Feedback on sleeve/<id>/feedback -> 'VIB <pwm> <ms> <seq>' lines on --haptic-out (here a
    file standing in for the driver's serial port); text cues give no line."""
    from protocol.messages import Feedback

    script = tmp_path / "op.yaml"
    script.write_text(SCRIPT)
    out = tmp_path / "motor.txt"
    port = free_port()
    p = procs.sleevelink("sleeve", "--id", "s1", "--source", "sim", "--script", str(script),
                         "--model-dir", str(tmp_path / "models"), "--listen", endpoint(port),
                         "--emg-every", "0", "--haptic-out", str(out))
    session = open_client(port, timeout=120)  # startup only: generous for a loaded machine
    wait_for(lambda: p.poll() is not None or
             status(session, "sleeve", "s1").get("calibration") == "from script", timeout=120, what="calibrated")
    cues = [Feedback(t_ns=1, cue="vibration", intensity=1.0, duration_s=0.5, text="FSM Idle/coarse-translation"),
            Feedback(t_ns=2, cue="text", intensity=0.0, duration_s=0.0, text="PG rejected: no arm angles"),
            Feedback(t_ns=3, cue="vibration", intensity=0.3, duration_s=0.5, text="arm1: grasp force 6.0 N")]
    put_when_subscribed(session, K.sleeve_feedback("s1"), *(encode(c) for c in cues))
    st = wait_for(lambda: (s := status(session, "sleeve", "s1"))["haptic"]["lines"] >= 2 and s, timeout=60,
                  what="haptic lines")
    assert out.read_text().splitlines() == ["VIB 255 500 1", "VIB 76 500 2"]
    assert st["feedback"] == {"vibration": 2, "text": 1} and st["haptic"]["last"] == "VIB 76 500 2"
    session.close()


def test_a_haptic_output_that_cannot_open_is_one_line(procs, tmp_path):
    p = procs.sleevelink("sleeve", "--id", "s1", "--source", "sim", "--haptic-out", str(tmp_path / "no" / "tty"))
    out, _ = p.communicate(timeout=180)  # startup only, but the machine may be loaded
    assert p.returncode == 2 and "--haptic-out" in out and "No such file or directory" in out
