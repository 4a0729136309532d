"""`sleevelink bench robots`: every registered kind at 240 Hz, >= 10x real time flat out,
<= 30 % of one core paced at real time (short runs here; the bench defaults are longer)."""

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
    # the bar on what stepping the world costs; the wall-clock figure also carries
    # whatever else this shared machine runs meanwhile, so it only has to be plausible
    assert row["realtime_factor_cpu"] >= 10.0, row
    assert row["realtime_factor"] >= 3.0 and row["realtime_factor"] <= row["realtime_factor_cpu"] * 1.1, row
    assert 0.0 < row["cpu_share"] <= 0.3, row
    assert row["paced_realtime_factor"] == pytest.approx(1.0, abs=0.1)
    assert kind in capsys.readouterr().out


def test_bench_rejects_an_unknown_kind():
    with pytest.raises(SystemExit) as e:
        bench.main(["--kinds", "submarine"])
    assert e.value.code == 2
