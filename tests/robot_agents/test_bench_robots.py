"""`sleevelink bench robots`: every registered kind at 240 Hz flat out, beside its own world
stepped bare, and paced at real time (short runs here; the bench defaults are longer).
The speeds are the bench's figures, not bars: only what holds on any host is asserted."""

from __future__ import annotations

import json

import pytest

from robot_agents import bench
from robot_agents.registry import BUILT_IN


@pytest.mark.parametrize("kind", sorted(BUILT_IN))
def test_bench_robot_kind(kind, tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert bench.main(["--kinds", kind, "--json", str(out), "--seconds", "4",
                       "--paced-seconds", "2", "--warmup", "1"]) == 0
    rows = json.loads(out.read_text())["robots"]
    assert [r["kind"] for r in rows] == [kind] and rows[0]["id"] == f"bench-{kind}"
    row = rows[0]
    # the robot's own logic costs something on top of bare physics, never less than nothing
    # (per CPU second of the stepping thread, so other load on the host does not enter)
    assert row["overhead_ratio"] == pytest.approx(row["bare_realtime_factor_cpu"] / row["realtime_factor_cpu"],
                                                  rel=0.01), row
    assert row["overhead_ratio"] > 0.8, row
    for k in ("realtime_factor", "realtime_factor_cpu", "bare_realtime_factor", "cpu_share"):
        assert row[k] > 0, (k, row)
    # paced: never faster than real time (slower only when the host cannot keep up)
    assert 0 < row["paced_realtime_factor"] <= 1.1, row
    assert kind in capsys.readouterr().out


def test_bench_rejects_an_unknown_kind():
    with pytest.raises(SystemExit) as e:
        bench.main(["--kinds", "submarine"])
    assert e.value.code == 2
