"""Load across namespaces: 8 sleeves and 12 robots at full rates for 60 s (slow)."""

from __future__ import annotations

import json

import load
import pytest

pytestmark = [pytest.mark.multihost, pytest.mark.slow]


def test_eight_sleeves_twelve_robots_lose_nothing_and_stay_flat(tmp_path, figures):
    """What must hold whatever else the machine runs: robots commanded throughout, the recorder's
    promises of protocol/qos.py kept (docs/ARCHITECTURE.md, "Quality of service": nothing lost
    of a lossless stream, every drop of a drop stream counted by the receiver), memory flat.
    The latency ratio under load is a measurement, not a pass/fail: it is written to the figures
    and printed by `sleevelink bench fleet` (a timed bar here would flake on 2 shared cores)."""
    result = load.run(sleeves=8, robots=12, seconds=60, baseline_s=20, startup_s=15, logdir=tmp_path / "logs")
    (tmp_path / "load.json").write_text(json.dumps(result, indent=2))
    lo, v = result["loaded"], result["verdict"]
    figures.update({"load_p99_ms": lo["latency_ms"]["p99"], "load_p99_ratio": v["p99_ratio"],
                    "unloaded_p99_ms": v["unloaded_p99"],
                    "load_recorder_lost": v["recorder_lost"], "load_memory_growth_mb": v["memory_growth_mb"]})
    # every robot was commanded through the whole minute: 40 decisions/s per robot
    assert lo["commands_applied"] >= 0.95 * 12 * 40 * 60, lo["commands_applied"]
    # robot_cmd is a drop stream (protocol/qos.py): a command may be shed under congestion, never
    # applied twice or invented, and every gap is counted (dropped_uncounted_by_key below)
    assert lo["commands_applied"] <= lo["commands_sent"], (lo["commands_applied"], lo["commands_sent"])
    rec = lo["recorder"]
    assert not rec["lossless_lost_by_key"], rec["lossless_lost_by_key"]
    assert not rec["dropped_uncounted_by_key"], (rec["dropped_uncounted_by_key"], rec["lost_by_key"])
    assert v["promises_kept"]
    figures["load_telemetry_drops_counted"] = rec["dropped_counted"]
    assert v["memory_flat"], lo["memory_mb"]
    assert lo["errors"] == 0
