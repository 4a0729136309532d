"""The recorder benchmark runs end to end and loses nothing (a smoke run, not a timed test)."""

import json

from tests.fleet.conftest import sleevelink


def test_bench_recorder_smoke(tmp_path):
    out = tmp_path / "recorder.json"
    r = sleevelink("bench", "recorder", "--seconds", "1", "--json", str(out), timeout=120)
    assert r.returncode == 0, r.stderr
    res = json.loads(out.read_text())
    assert res["lost"] == 0 and res["written"] == res["published"] > 1000
    assert res["recorder_msgs_per_s"] > 0 and res["bare_writer_msgs_per_s"] > 0
    assert res["payload_bytes"] == 200
