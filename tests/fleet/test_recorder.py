"""The recorder over real Zenoh: file content, independent checks, kill -9 + repair, SIGTERM, disk full."""

from __future__ import annotations

import json
import signal
import subprocess
import time

import numpy as np
import pytest
from mcap.reader import make_reader

from fleet.mcap_read import Recording, RecordingError
from protocol.messages import EmgBlock, Feedback, ImuSample, RobotState, decode, encode
from tests.fleet.conftest import blocking_publisher, mcap_files, query_status, rerun_mcap, sleevelink, wait_status

SID = "s1"


def emg_payloads(n: int, t0: int) -> list[bytes]:
    rng = np.random.default_rng(0)
    return [encode(EmgBlock(seq=i + 1, t_ns=t0 + i * 25_000_000, fs=1000.0,
                            samples=rng.normal(size=(25, 16)).astype(np.float32))) for i in range(n)]


def imu_payloads(n: int, t0: int) -> list[bytes]:
    return [encode(ImuSample(seq=i + 1, t_ns=t0 + i * 10_000_000, forearm=(0.0, -10.0 + i % 20, 5.0)))
            for i in range(n)]


def start_recorder(procs, net, out, *extra, role="--listen"):
    return procs("record", "--id", "rec", "--namespace", net["ns"], role, net["ep"],
                 "--out", str(out), "--status-timeout", "0.5", *extra)


def ready(probe):
    return wait_status(probe, "recorder", "rec", lambda s: s["state"] == "recording")


def read_back(path: str) -> dict[str, list]:
    out: dict[str, list] = {}
    with open(path, "rb") as f:
        for _s, ch, m in make_reader(f).iter_messages(log_time_order=True):
            out.setdefault(ch.topic, []).append((ch, m))
    return out


def test_sigterm_finishes_a_file_that_passes_independent_checks(procs, net, test_agent, tmp_path):
    probe = test_agent(listen=True)  # up before the recorder, so its status is in the metadata
    rec = start_recorder(procs, net, tmp_path / "rec", "--chunk-s", "0.3", role="--connect")
    ready(probe)
    ns = net["ns"]
    t0 = time.time_ns() - 20_000_000_000  # source times before receive times, as live
    emg, imu = emg_payloads(300, t0), imu_payloads(200, t0)
    pe = blocking_publisher(probe, f"{ns}/sleeve/{SID}/emg")
    pi = blocking_publisher(probe, f"{ns}/sleeve/{SID}/imu")
    pc = blocking_publisher(probe, f"{ns}/sleeve/{SID}/calibration")
    for p in emg:
        pe.put(p)
    for p in imu:
        pi.put(p)
    report = {"model_id": "svm-abc123", "accuracy": 0.97}
    pc.put(json.dumps(report))
    pe.put(b"\x01 not msgpack")  # recorded as received; publish time falls back to receive time
    st = wait_status(probe, "recorder", "rec", lambda s: s["flushed"] == 502)
    assert st["messages_per_channel"][f"{ns}/sleeve/{SID}/emg"] == 301
    assert st["publish_time_fallbacks"] == 1 and st["attachments"] == 1 and st["drops"] == 0
    rec.signal(signal.SIGTERM)
    rc, _out, err = rec.wait()
    assert rc == 0, err
    [path] = mcap_files(tmp_path / "rec")

    check = rerun_mcap("check", path)
    assert check.returncode == 0, check.stdout + check.stderr
    assert "PROBLEM" not in check.stdout, check.stdout
    info = rerun_mcap("info", path)
    assert info.returncode == 0, info.stderr
    assert "502" in info.stdout and "zstd" in info.stdout

    got = read_back(path)
    emg_rec = got[f"{ns}/sleeve/{SID}/emg"]
    assert [m.data for _c, m in emg_rec[:300]] == emg
    assert emg_rec[300][1].data == b"\x01 not msgpack"
    assert emg_rec[300][1].publish_time == emg_rec[300][1].log_time
    for (ch, m), payload in zip(got[f"{ns}/sleeve/{SID}/imu"], imu):
        msg = decode(payload)
        assert (m.data, m.publish_time, m.sequence) == (payload, msg.t_ns, msg.seq)
        assert ch.message_encoding == "msgpack" and ch.metadata["type"] == "imu"
        assert m.log_time > m.publish_time
    cal_ch, cal = got[f"{ns}/sleeve/{SID}/calibration"][0]
    assert cal_ch.message_encoding == "json" and json.loads(cal.data) == report

    with Recording(path) as r:
        meta = r.metadata()
        assert meta["recorder"]["namespace"] == ns
        assert f"{ns}/test/probe/status" in meta["status"]  # every agent's status at start
        [att] = r.attachments()
        assert att.name == f"calibration/{SID}/svm-abc123.json" and json.loads(att.data) == report
        assert r.message_count == 502


def test_kill9_then_repair_keeps_exactly_what_was_flushed(procs, net, test_agent, tmp_path):
    # chunks close by size only (0.5 MB, about 300 blocks), so what is flushed cannot change before the kill
    rec = start_recorder(procs, net, tmp_path / "rec", "--chunk-s", "600", "--chunk-mb", "0.5")
    probe = test_agent()
    ready(probe)
    pe = blocking_publisher(probe, f"{net['ns']}/sleeve/{SID}/emg")
    payloads = emg_payloads(400, time.time_ns())
    for p in payloads:
        pe.put(p)
    st = wait_status(probe, "recorder", "rec", lambda s: s["received"] == 400 and s["flushed"] > 0)
    flushed = st["flushed"]
    assert 250 < flushed < 400  # one whole chunk on disk, the rest in the open one
    rec.p.kill()  # kill -9 while the second chunk is still open
    rec.wait()
    [path] = mcap_files(tmp_path / "rec")

    with pytest.raises(RecordingError, match="truncated MCAP file"):
        Recording(path)
    fixed = str(tmp_path / "fixed.mcap")
    r = sleevelink("record", "repair", path, "-o", fixed)
    assert r.returncode == 0, r.stderr
    assert f"{flushed} messages" in r.stdout
    assert rerun_mcap("check", fixed).returncode == 0
    with Recording(fixed) as rf:
        assert rf.message_count == flushed
        assert [m.data for _c, m in rf.messages()] == payloads[:flushed]
        assert "recorder" in rf.metadata()


def test_rotation_splits_into_finished_files(procs, net, test_agent, tmp_path):
    rec = start_recorder(procs, net, tmp_path / "rec", "--chunk-s", "0.2", "--rotate-s", "0.5")
    probe = test_agent()
    ready(probe)
    pe = blocking_publisher(probe, f"{net['ns']}/sleeve/{SID}/emg")
    payloads = emg_payloads(60, time.time_ns())
    for p in payloads:
        pe.put(p)
        time.sleep(0.025)
    wait_status(probe, "recorder", "rec", lambda s: s["flushed"] == 60)
    rec.signal(signal.SIGTERM)
    assert rec.wait()[0] == 0
    files = mcap_files(tmp_path / "rec")
    assert len(files) >= 2
    seen = []
    for f in files:
        with Recording(f) as r:
            assert "recorder" in r.metadata()
            seen += [m.data for _c, m in r.messages()]
    assert seen == payloads


@pytest.fixture
def tiny_disk(tmp_path):
    d = tmp_path / "tiny"
    d.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(d)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.decode().strip()}")
    yield d
    subprocess.run(["umount", "-l", str(d)], check=False)


def test_disk_full_stops_cleanly_and_keeps_what_it_wrote(procs, net, test_agent, tiny_disk):
    rec = start_recorder(procs, net, tiny_disk, "--chunk-s", "0.1")
    probe = test_agent()
    ready(probe)
    pe = blocking_publisher(probe, f"{net['ns']}/sleeve/{SID}/emg")
    rng = np.random.default_rng(1)
    t0 = time.time_ns()
    i = 0
    while query_status(probe, "recorder", "rec")["recording"]:
        for _ in range(50):  # incompressible blocks: 1 MiB fills in a few hundred
            i += 1
            pe.put(encode(EmgBlock(seq=i, t_ns=t0 + i, samples=rng.normal(size=(50, 16)).astype(np.float32))))
        time.sleep(0.05)
        assert i < 20_000, "the disk never filled"
    # the run loop turns the error into its state on its next turn: wait for that turn, not a race
    st = wait_status(probe, "recorder", "rec", lambda s: s["state"] != "recording")
    assert st["error"].startswith("disk full") and st["state"].startswith("stopped: disk full")
    assert 0 < st["flushed"] < i
    pe.put(encode(EmgBlock(seq=i + 1, t_ns=t0, samples=np.zeros((1, 16), np.float32))))
    wait_status(probe, "recorder", "rec", lambda s: s["drops"] > 0)  # later messages are counted, not written
    rec.signal(signal.SIGTERM)
    rc, _out, err = rec.wait()
    assert rc == 1 and "disk full" in err
    [path] = mcap_files(tiny_disk)
    with Recording(path) as r:  # the summary fitted once the partial chunk was cut back
        assert r.message_count == st["flushed"]
        assert sum(1 for _ in r.messages()) == st["flushed"]


def test_a_sleeve_that_calibrates_gets_an_attachment_per_model(procs, net, test_agent, tmp_path):
    from runtime.agent import Agent
    from runtime.session import ZenohSettings
    rec = start_recorder(procs, net, tmp_path / "rec", "--chunk-s", "0.2")
    probe = test_agent()
    ready(probe)
    sleeve = Agent("sleeve", "s7", ZenohSettings(connect=[net["ep"]]).validate(), namespace=net["ns"]).open()
    # a model taken before the recorder listened: found by its status, its report asked for
    model = {"model_id": "s7-m1", "calibration": "from script", "cv_accuracy": 0.91, "emg_levels": {"rest": [0.1]}}
    sleeve.status_extra = lambda: {"model_id": model["model_id"]}
    sleeve.queryable(sleeve.keys.sleeve_calibration("s7"), lambda q: q.reply(q.key_expr, json.dumps(
        {"ok": True, "report": dict(model)})))
    try:
        wait_status(probe, "recorder", "rec", lambda s: s["attachments"] == 1)
        model.update(model_id="s7-m2", calibration="operator")  # the operator recalibrated: the report is put
        sleeve.session.put(sleeve.keys.sleeve_calibration_report("s7"), json.dumps(model))
        seen = wait_status(probe, "recorder", "rec", lambda s: s["attachments"] == 2)["model_watch"]["sleeve_statuses"]
        # two later looks at the sleeve's status, which names s7-m2: the put report is not attached again
        st = wait_status(probe, "recorder", "rec", lambda s: s["model_watch"]["sleeve_statuses"] > seen + 1)
        assert st["attachments"] == 2 and "s7/s7-m1" in st["model_watch"]["reports_asked"], st
    finally:
        sleeve.close()
    rec.signal(signal.SIGTERM)
    assert rec.wait()[0] == 0
    [path] = mcap_files(tmp_path / "rec")
    with Recording(path) as r:
        atts = {a.name: json.loads(a.data) for a in r.attachments()}
    with Recording(path) as r:
        names = [a.name for a in r.attachments()]
    assert sorted(names) == ["calibration/s7/s7-m1.json", "calibration/s7/s7-m2.json"]  # once each
    assert atts["calibration/s7/s7-m1.json"]["emg_levels"] == {"rest": [0.1]}  # the whole report
    assert atts["calibration/s7/s7-m2.json"]["calibration"] == "operator"
    assert rerun_mcap("check", path).returncode == 0


@pytest.mark.parametrize("args, words", [
    (["--keys", "a/?"], "--keys 'a/?': not a key expression"),
    (["--rotate-s", "0"], "--rotate-s 0.0: must be positive"),
    (["--rotate-mb", "5", "--rotate-s", "5"], "not allowed with argument"),
    (["--manifest", "/nonexistent.yaml"], "--manifest /nonexistent.yaml: no such file"),
    (["--out", "/proc/nope"], "--out /proc/nope: cannot create"),
])
def test_bad_command_lines_are_named(args, words):
    r = sleevelink("record", *args)
    assert r.returncode == 2 and words in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_the_message_type_travels_in_the_zenoh_encoding(procs, net, test_agent, tmp_path):
    """A stranger's subscriber reads the type off each sample; the recorder's channel takes it from
    there, even on a key whose type the contract does not fix."""
    rec = start_recorder(procs, net, tmp_path / "rec", "--chunk-s", "0.2")
    probe = test_agent()
    ready(probe)
    seen: list[str] = []
    sub = probe.session.declare_subscriber(f"{net['ns']}/**", lambda s: seen.append(str(s.encoding)))
    state_key, odd_key = probe.keys.robot_state("r1"), probe.keys.bench("typed")
    blocking_publisher(probe, state_key).undeclare()  # the recorder's subscription has reached the probe
    p_state, p_odd = probe.publisher(state_key), probe.publisher(odd_key)
    p_state.put(RobotState(t_ns=time.time_ns(), kind="rover"))
    p_odd.put(Feedback(t_ns=time.time_ns(), cue="text", text="hello"))
    wait_status(probe, "recorder", "rec", lambda s: s["flushed"] == 2)
    sub.undeclare()
    assert sorted(seen) == ["application/msgpack;feedback", "application/msgpack;robot_state"]
    rec.signal(signal.SIGTERM)
    assert rec.wait()[0] == 0
    [path] = mcap_files(tmp_path / "rec")
    got = read_back(path)
    assert got[state_key][0][0].metadata["type"] == "robot_state"
    assert got[odd_key][0][0].metadata["type"] == "feedback"  # no key rule knows this one


def test_samples_lost_on_the_way_are_counted_by_the_recorder(procs, net, test_agent, tmp_path):
    """A publisher that drops under congestion bursts 64 kB blocks at a recorder with a one-sample
    queue: zenoh.ext's sample-miss detection counts what never came, so received + missed is
    exactly what was published."""
    start_recorder(procs, net, tmp_path / "rec", "--fifo", "1", "--no-fsync")
    probe = test_agent()
    ready(probe)
    key = probe.keys.sleeve_emg(SID)
    blocking_publisher(probe, key).undeclare()
    pub = probe.publisher(key)  # EMG's QoS: congestion control DROP (protocol/qos.py)
    block = EmgBlock(t_ns=time.time_ns(), fs=1000.0, samples=np.zeros((1000, 16), np.float32))
    n = 2000
    for _ in range(n):
        pub.put(block)
    time.sleep(1.0)
    pub.put(block)  # one after the burst: a gap at the burst's end shows too
    st = wait_status(probe, "recorder", "rec", lambda s: s["received"] + s["samples_missed"] == n + 1, timeout=30)
    assert st["samples_missed"] > 0, st  # the burst overran the queue: the test measured something
    assert list(st["samples_missed_by_publisher"].values()) == [st["samples_missed"]]  # one publisher
