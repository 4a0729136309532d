"""The recorder's pieces offline: envelope reading, time/size chunking, calibration messages."""

from __future__ import annotations

import json

import msgpack
import numpy as np
import pytest
from mcap.reader import make_reader

from fleet.envelope import seq_and_time
from fleet.recorder import Recorder, RecorderConfig
from protocol.messages import MESSAGE_TYPES, EmgBlock, GestureDecision, encode

T = 1_800_000_000_000_000_000


@pytest.mark.parametrize("name", sorted(MESSAGE_TYPES))
def test_envelope_of_every_message_type(name):
    for seq in (1, 200, 70_000, 2**33):
        msg = MESSAGE_TYPES[name](seq=seq, t_ns=T + seq)
        assert seq_and_time(encode(msg)) == (seq, T + seq)


def test_envelope_is_read_by_name_in_any_order_else_none():
    late = msgpack.packb({"text": "x" * 80, "seq": 5, "t_ns": 9})  # another order, a long field first
    assert seq_and_time(late) == (5, 9)
    assert seq_and_time(b"\x01 not msgpack") is None
    assert seq_and_time(msgpack.packb([1, 2, 3])) is None
    assert seq_and_time(msgpack.packb({"seq": True, "t_ns": 1})) is None
    assert seq_and_time(b"") is None


def record(tmp_path, samples, **cfg):
    rec = Recorder(RecorderConfig(out_dir=str(tmp_path), fsync=False, **cfg))
    rec.start([])
    for key, data, t in samples:
        rec.on_sample(key, data, t)
        rec.tick(t)
    rec.finish()
    [path] = rec.files
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        msgs = [(c.topic, m) for _s, c, m in reader.iter_messages()]
        atts = list(reader.iter_attachments())
    return rec, summary, msgs, atts


def test_chunks_close_on_time_and_on_size(tmp_path):
    g = [("sleevelink/sleeve/s1/gesture", encode(GestureDecision(seq=i + 1, t_ns=T + i)), T + i * 100_000_000)
         for i in range(30)]  # 3 s of decisions, 10 per second
    _rec, summary, msgs, _ = record(tmp_path / "a", g, chunk_s=1.0)
    assert len(summary.chunk_indexes) == 3
    assert all(c.message_end_time - c.message_start_time <= 1_000_000_000 for c in summary.chunk_indexes)
    assert [m.sequence for _t, m in msgs] == list(range(1, 31))
    rng = np.random.default_rng(0)
    e = [("sleevelink/sleeve/s1/emg",
          encode(EmgBlock(seq=i + 1, t_ns=T, samples=rng.normal(size=(100, 16)).astype(np.float32))), T + i)
         for i in range(200)]  # 6.4 KB each within one millisecond
    _rec, summary, msgs, _ = record(tmp_path / "b", e, chunk_bytes=1 << 18)
    assert len(summary.chunk_indexes) == 5
    assert max(c.uncompressed_size for c in summary.chunk_indexes) < (1 << 18) + 7000
    assert summary.statistics.message_count == 200 == len(msgs)


def test_calibration_reports_become_json_messages_and_attachments(tmp_path):
    good = json.dumps({"model_id": "s1-x", "cv_accuracy": 0.9}).encode()
    samples = [("sleevelink/sleeve/s1/calibration", good, T), ("sleevelink/sleeve/s1/calibration", b"{bad", T + 1)]
    rec, summary, msgs, atts = record(tmp_path, samples)
    assert [a.name for a in atts] == ["calibration/s1/s1-x.json"] and atts[0].data == good
    assert [m.data for _t, m in msgs] == [good, b"{bad"]
    assert [c.message_encoding for c in summary.channels.values()] == ["json"]
    assert rec.status()["attachments"] == 1


def test_a_writer_failure_stops_recording_and_says_why(tmp_path):
    import time

    def broken(_chunk):
        raise OSError(5, "Input/output error")

    rec = Recorder(RecorderConfig(out_dir=str(tmp_path), fsync=False))
    rec.start([])
    key = "sleevelink/sleeve/s1/gesture"
    rec.on_sample(key, encode(GestureDecision(seq=1, t_ns=T)), T)
    rec.tick(T + 2_000_000_000)  # the first chunk is due
    end = time.monotonic() + 5
    while rec.flushed < 1 and time.monotonic() < end:
        time.sleep(0.01)
    rec.file.write_chunk = broken  # the next write fails
    rec.on_sample(key, encode(GestureDecision(seq=2, t_ns=T)), T + 3_000_000_000)
    rec.tick(T + 5_000_000_000)
    assert rec.stopped.wait(5)
    rec.on_sample(key, encode(GestureDecision(seq=3, t_ns=T)), T + 6_000_000_000)
    rec.finish()
    st = rec.status()
    assert st["recording"] is False and st["error"].startswith("write error (Input/output error)")
    assert st["flushed"] == 1 and st["drops"] == 1
    with open(rec.files[0], "rb") as f:  # finished with what reached the disk
        assert make_reader(f).get_summary().statistics.message_count == 1
