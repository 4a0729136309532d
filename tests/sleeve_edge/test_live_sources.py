"""Live sleeves: a real LSL outlet streaming a real recorded session, and BrainFlow's synthetic board.

LSL discovery stays on this machine (tests/conftest.py sets LSLAPICFG to
tests/data/lsl_api.cfg for this process and every process it starts).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from protocol.keys import Keys
from protocol.messages import GestureDecision, decode
from sleeve_edge.settings import RETURNING
from tests.conftest import ROOT, endpoint, free_port, open_client, put_when_subscribed, wait_for

sys.path.insert(0, str(Path(__file__).parent))
from lsl_outlet import recorded_test_part  # noqa: E402

SESSION = ROOT / "tests" / "data" / "myo-sample" / "_readings_right_hand" / "12345-1"
OUTLET = Path(__file__).parent / "lsl_outlet.py"
K = Keys()
# The sleeve declares a stream lost after HealthLimits.lost_after_ms = 250 ms without samples,
# checked every poll (20 ms). The issue allows 500 ms: the 230 ms left is the margin for the
# outlet's last chunk in flight and the agent process being scheduled late on a loaded machine.
LOST_WITHIN_MS = 500


def status(session, aid="s1"):
    replies = list(session.get(K.status("sleeve", aid), timeout=5.0))
    return json.loads(replies[0].ok.payload.to_bytes())


def read_line(p: subprocess.Popen, timeout: float = 60.0) -> dict:
    """The outlet's next JSON line (it prints one at its first sample and one at its stop)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = p.stdout.readline()
        if line.startswith("{"):
            return json.loads(line)
        if not line and p.poll() is not None:
            raise AssertionError(f"outlet exited with {p.returncode}")
    raise AssertionError("no line from the outlet")


def scored_accuracy(decisions, starts, labels, scored, fs, window_ms):
    """Accuracy of the decisions whose whole window lies in one labelled stretch of the test part."""
    w = int(round(window_ms * fs / 1000))
    correct = total = 0
    for d in decisions:
        # the decision's window ends at sample i: which outlet run stamped it, and where
        t0, first = max((s for s in starts if s[0] <= d.t_ns + 10**6), key=lambda s: s[0])
        i = first + int(round((d.t_ns - t0) * fs / 1e9))
        a = i - w + 1
        if a < 0 or i >= len(labels) or not scored[a:i + 1].all() or (labels[a:i + 1] != labels[i]).any():
            continue  # a transition, or outside the offline test part
        total += 1
        correct += int((0 if d.rejected else d.class_index) == labels[i])
    return correct, total


@pytest.mark.slow
def test_lsl_real_session_matches_offline_and_reports_loss(procs, tmp_path):
    model = tmp_path / "m.json"
    out = subprocess.run([sys.executable, "-m", "sleevelink.cli", "dataset", "train", str(SESSION),
                          "--session", "12345-1", "--out", str(model)], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    # it carries the fuzzy grasp's calibration, as a sleeve's own does (protocol/emg_levels.py)
    levels = json.loads(model.read_text())["report"]["emg_levels"]
    assert {"rest", "fist"} <= set(levels) and all(len(v) == 8 for v in levels.values())  # the sample's gestures
    assert max(levels["fist"]) > max(levels["rest"])
    ev = tmp_path / "eval.json"
    out = subprocess.run([sys.executable, "-m", "sleevelink.cli", "dataset", "eval", str(SESSION), "--json", str(ev)],
                         cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    offline = json.loads(ev.read_text())["mean_accuracy"]

    x, labels, scored, fs = recorded_test_part(SESSION)
    cut = int(len(x) * 0.6)
    a = procs.start([sys.executable, str(OUTLET), str(SESSION), "--start", "0", "--stop", str(cut)])
    port = free_port()
    agent = procs.sleevelink("sleeve", "--id", "s1", "--source", "lsl:type=EMG", "--model", str(model),
                             "--listen", endpoint(port), "--emg-every", "0")
    session = open_client(port, timeout=90.0)  # it resolves the stream first; a loaded machine is slow
    got: list[GestureDecision] = []
    sub = session.declare_subscriber(K.sleeve_gesture("s1"), lambda s: got.append(decode(s.payload.to_bytes())))
    starts = [(read_line(a)["t0_ns"], 0)]
    stop = read_line(a, timeout=120)
    # (a machine loaded enough to stall the outlet for lost_after_ms makes an earlier, real loss:
    # the loss of this test is the one declared after the outlet's stop)
    st = wait_for(lambda: (s := status(session))["health"]["state"] == "lost" and
                  s["health"]["lost_at_ns"] > stop["t_ns"] and s, timeout=10, what="lost")
    losses = st["health"]["lost"]
    lost_ms = (st["health"]["lost_at_ns"] - stop["t_ns"]) / 1e6
    assert lost_ms <= LOST_WITHIN_MS, f"stream declared lost {lost_ms:.0f} ms after the outlet stopped"
    time.sleep(1.0)  # lost for a while: only "stream lost" may go out
    b = procs.start([sys.executable, str(OUTLET), str(SESSION), "--start", str(cut)])
    starts.append((read_line(b)["t0_ns"], cut))
    back = wait_for(lambda: (s := status(session))["health"]["back"] == losses and s, timeout=30, what="back")
    assert back["health"]["state"] != "lost" and back["health"]["back_at_ns"] > st["health"]["lost_at_ns"]
    read_line(b, timeout=120)
    # the second outlet's end is a second loss
    final = wait_for(lambda: (s := status(session))["health"]["lost"] > losses and s["health"]["state"] == "lost"
                     and s, timeout=10, what="lost again")
    sub.undeclare()
    session.close()
    assert agent.poll() is None
    first_lost = next(i for i, d in enumerate(got) if d.reason == "stream_lost" and d.t_ns > stop["t_ns"])
    assert (got[first_lost].t_ns - stop["t_ns"]) / 1e6 <= LOST_WITHIN_MS
    resumed = next(i for i, d in enumerate(got) if i > first_lost and d.reason != "stream_lost")
    lost_run = got[first_lost:resumed]
    assert len(lost_run) >= 8  # announced every 100 ms for over a second
    assert all(d.rejected and d.reason == "stream_lost" for d in lost_run)
    assert got[resumed].t_ns >= starts[1][0], "a decision between the loss and the return"
    after = [d for d in got[resumed:] if not d.rejected]
    assert len(after) > 100, "decisions did not resume"

    lost_again = next(i for i, d in enumerate(got) if i > resumed and d.reason == "stream_lost"
                      and d.t_ns >= final["health"]["lost_at_ns"])
    assert all(d.reason == "stream_lost" for d in got[lost_again:])
    live = [d for d in got if d.reason != "stream_lost"]
    correct, total = scored_accuracy(live, starts, labels, scored, fs, live[0].window_ms)
    assert total > 0.6 * scored.sum() / (fs * 0.025)  # most of the test part's windows were decided
    acc = correct / total
    print(f"live accuracy {acc * 100:.2f} % over {total} windows, offline {offline * 100:.2f} %, "
          f"lost after {lost_ms:.0f} ms; {final['health']['lost'] - 2} losses by stalls")
    assert abs(acc - offline) <= 0.03
    assert final["fs"] == fs and final["channels"] == 8 and final["source_info"]["stream"] == "test-sleeve"


@pytest.mark.slow
def test_brainflow_synthetic_waits_for_calibration_then_decides(procs, tmp_path):
    port = free_port()
    models = tmp_path / "models"
    agent = procs.sleevelink("sleeve", "--id", "s1", "--source", "brainflow:synthetic", "--model-dir", str(models),
                             "--listen", endpoint(port), "--emg-every", "0")
    session = open_client(port, timeout=90.0)
    # no model: it streams and reports its health and the board's rate, and decides nothing
    st = wait_for(lambda: (s := status(session))["health"]["measured_rate_hz"] and s, timeout=30, what="rate")
    assert st["waiting_for_calibration"] and st["decisions"] == 0
    assert st["fs"] == 250.0 and st["channels"] == 16 and st["source_info"]["board"] == "Synthetic"
    assert abs(st["health"]["measured_rate_hz"] - 250.0) < 12.5 and st["health"]["state"] == "ok"
    cal = subprocess.run([sys.executable, "-m", "sleevelink.cli", "calibrate", "--sleeve", "s1", "--connect",
                          endpoint(port), "--seconds", "1.5", "--gestures", "rest,fist", "--countdown", "0",
                          "--png", str(tmp_path / "c.png")], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert cal.returncode == 0, cal.stderr
    assert "cross-validated accuracy" in cal.stdout and (tmp_path / "c.png").is_file()
    wait_for(lambda: status(session)["decisions"] > 20, timeout=30, what="decisions after calibration")
    session.close()
    agent.terminate()
    agent.wait(timeout=30)

    # the stored model, given with --model, is used from the first sample
    port = free_port()
    procs.sleevelink("sleeve", "--id", "s2", "--source", "brainflow:synthetic", "--model", str(models / "s1.json"),
                     "--listen", endpoint(port), "--emg-every", "0")
    session = open_client(port, timeout=90.0)
    got = []
    sub = session.declare_subscriber(K.sleeve_gesture("s2"), lambda s: got.append(decode(s.payload.to_bytes())))
    wait_for(lambda: len(got) > 40, timeout=60, what="decisions published")
    st = status(session, "s2")
    sub.undeclare()
    session.close()
    assert st["calibration"].startswith("from ") and not st["waiting_for_calibration"]
    assert st["fs"] == 250.0 and st["channels"] == 16 and st["health"]["nominal_rate_hz"] == 250.0
    assert {d.class_name for d in got} <= {"rest", "fist"}
    ts = [d.t_ns for d in got]
    assert all(b > a for a, b in zip(ts, ts[1:]))


def test_a_model_for_another_stream_is_one_clear_line(procs, tmp_path):
    model = tmp_path / "m"
    out = subprocess.run([sys.executable, "-m", "sleevelink.cli", "dataset", "train", str(SESSION), "--out",
                          str(model) + ".json"], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    bad = subprocess.run([sys.executable, "-m", "sleevelink.cli", "sleeve", "--id", "s1", "--source",
                          "brainflow:synthetic", "--model", str(model) + ".json"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines()[-1] == (
        f"sleevelink sleeve: {model}.json: trained for 8 channels at 200 Hz; the source streams 16 channels at 250 Hz")
    for source, why in (("lsl:kind=EMG", "expected lsl:PROP=VALUE"), ("brainflow:toaster", "not a BrainFlow board"),
                        ("brainflow:synthetic,port=1", "expected KEY=VALUE")):
        r = subprocess.run([sys.executable, "-m", "sleevelink.cli", "sleeve", "--id", "s1", "--source", source],
                           cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and why in r.stderr, r.stderr


SIM_SCRIPT = """
vocabulary: biosleeve16
calibration: {seconds_per_gesture: 2, gestures: [rest, fist], force: [0.4, 1.0]}
timeline:
  - {gesture: rest, duration_s: 1.0, force: 0.5}
  - {gesture: fist, duration_s: 1.0, force: 0.8}
"""


def test_lsl_out_carries_decisions_and_feedback_cues(procs, tmp_path):
    import pylsl

    from protocol.messages import Feedback, encode

    script = tmp_path / "op.yaml"
    script.write_text(SIM_SCRIPT)
    port = free_port()
    procs.sleevelink("sleeve", "--id", "s7", "--source", "sim", "--script", str(script), "--model-dir",
                     str(tmp_path / "models"), "--listen", endpoint(port), "--emg-every", "0", "--lsl-out")
    found = pylsl.resolve_byprop("name", "sleevelink-s7-gestures", 1, 90.0)
    assert found and found[0].type() == "Gestures" and found[0].nominal_srate() == pylsl.IRREGULAR_RATE
    gestures = pylsl.StreamInlet(found[0])
    cues = pylsl.StreamInlet(pylsl.resolve_byprop("name", "sleevelink-s7-feedback", 1, 30.0)[0])
    cues.open_stream(timeout=10.0)
    session = open_client(port, timeout=60.0)
    samples, stamps = [], []
    deadline = time.monotonic() + 60
    while len(samples) < 40 and time.monotonic() < deadline:
        chunk, ts = gestures.pull_chunk(timeout=1.0)
        samples += [json.loads(c[0]) for c in chunk]
        stamps += ts
    assert len(samples) >= 40
    assert {s["class_name"] for s in samples} <= {"rest", "fist"} and all(0 <= s["confidence"] <= 1 for s in samples)
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert abs(stamps[-1] - pylsl.local_clock()) < 5.0  # on LSL's clock, beside the EMG
    put_when_subscribed(session, K.sleeve_feedback("s7"), encode(Feedback(
        t_ns=time.time_ns(), cue="vibration", intensity=0.8, duration_s=0.2, text="command set arm")))
    cue, _t = cues.pull_sample(timeout=30.0)
    assert json.loads(cue[0]) == {"cue": "vibration", "intensity": 0.8, "duration_s": 0.2, "text": "command set arm"}
    st = status(session, "s7")
    assert st["lsl_out"]["feedback"] == 1 and st["lsl_out"]["gestures"] >= 40
    session.close()


@pytest.mark.slow
def test_calibrate_adapt_uses_the_earlier_calibration(procs, tmp_path):
    script = tmp_path / "op.yaml"
    script.write_text(SIM_SCRIPT)
    port = free_port()
    procs.sleevelink("sleeve", "--id", "s8", "--source", "sim", "--script", str(script), "--model-dir",
                     str(tmp_path / "models"), "--listen", endpoint(port), "--emg-every", "0")
    session = open_client(port, timeout=90.0)
    wait_for(lambda: status(session, "s8")["calibration"] == "from script", timeout=90, what="calibrated")

    def calibrate(*extra):
        return subprocess.run([sys.executable, "-m", "sleevelink.cli", "calibrate", "--sleeve", "s8", "--connect",
                               endpoint(port), "--seconds", "1.5", "--gestures", "rest,fist", "--countdown", "0",
                               "--png", str(tmp_path / "c.png"), "--json", str(tmp_path / "r.json"), *extra],
                              cwd=ROOT, capture_output=True, text=True, timeout=300)

    first = calibrate("--adapt")  # nothing to adapt from yet: one clear line
    assert first.returncode == 2 and "no earlier calibration" in first.stderr
    assert calibrate().returncode == 0
    again = calibrate("--adapt")
    assert again.returncode == 0, again.stderr
    assert "adapted (class-shifted) from 1 earlier calibration(s)" in again.stdout
    report = json.loads((tmp_path / "r.json").read_text())["report"]
    assert report["adaptation"] == "class-shifted" and report["accuracy_on_new_recordings"] > 0.9
    # the adapted model decides with the returning user's pipeline (settings.RETURNING)
    assert status(session, "s8")["settings"]["features"] == list(RETURNING.features)
    assert len(list((tmp_path / "models" / "s8.sessions").glob("*.npz"))) == 2
    session.close()
