import json

from sleeve_edge.bench import main


def test_bench_writes_the_named_fields(tmp_path):
    out = tmp_path / "b.json"
    assert main(["--json", str(out), "--stream-s", "2"]) == 0
    r = json.loads(out.read_text())
    for k in ("window_latency_p50_ms", "window_latency_p99_ms", "realtime_factor_16ch_1khz",
              "realtime_factor_8ch_200hz", "window_latency_p99_ms_8ch_200hz", "peer_realtime_factor",
              "ratio_to_peer", "ratio_to_peer_8ch_200hz"):
        assert r[k] > 0, k
    assert r["window_latency_p50_ms"] <= r["window_latency_p99_ms"]
    assert r["configs"]["16ch_1khz"]["decisions"] == (2000 - 240) // 25 + 1 - 100 // 25  # after settling
    assert r["configs"]["8ch_200hz"]["channels"] == 8
    # the peer decides at the same window and step on the same stream: as many decisions
    c = r["configs"]["16ch_1khz"]
    assert abs(c["peer_decisions"] - c["decisions"]) <= 1, (c["peer_decisions"], c["decisions"])
    assert r["ratio_to_peer"] == c["realtime_factor"] / c["peer_realtime_factor"]
