"""The accuracy bars on the real myo-readings recordings, with the reference split of their SOURCE.md.

Runs where the recordings are: $SLEEVELINK_MYO_DATA, or ../shared/data/myo-readings beside
the checkout (CI sets the variable when that folder is there); skipped elsewhere.
"""

import json
import os
import subprocess
from pathlib import Path

import pytest

from tests.conftest import ROOT, SLEEVELINK

DATA = Path(os.environ.get("SLEEVELINK_MYO_DATA") or ROOT.parent / "shared" / "data" / "myo-readings")
pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason=f"no myo-readings recordings at {DATA}")


def evaluate(tmp_path, protocol: str, *extra: str) -> dict:
    out = tmp_path / f"{protocol}.json"
    done = subprocess.run([*SLEEVELINK, "dataset", "eval", str(DATA), "--protocol", protocol, *extra,
                           "--json", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(out.read_text())


def test_within_session_at_the_default_settings(tmp_path):
    r = evaluate(tmp_path, "within-session")
    assert len(r["sessions"]) >= 29
    # the settings' share of the delay (window/2 + vote); the compute part is a measurement
    # that moves with the machine, reported beside it
    assert r["controller_delay_ms"] - r["compute_ms_per_window"] <= 125.0 and r["compute_ms_per_window"] > 0
    assert r["mean_accuracy"] >= 0.96, r["mean_accuracy"]
    # the ragged file is named with its line, and the rest of the data is still used
    assert any("19999-2/2.txt:" in w for w in r["warnings"])


def test_one_shot(tmp_path):
    r = evaluate(tmp_path, "one-shot")
    assert r["mean_accuracy"] >= 0.85, r["mean_accuracy"]


def test_a_returning_user_with_one_repetition_a_gesture(tmp_path):
    """Issue 13's goal, on the cross-session protocol's real data end to end: the earlier sessions
    plus one new repetition of each gesture reach a mean of 93 % on the new session's test part
    (the adaptation and its pipeline chosen on training parts alone, docs/sleeve_edge.md)."""
    r = evaluate(tmp_path, "cross-session", "--adapt-reps", "1")
    assert len(r["sessions"]) >= 29 and r["adapt"] == "class-shifted"
    assert r["mean_accuracy"] >= 0.93, r["mean_accuracy"]
    assert r["controller_delay_ms"] - r["compute_ms_per_window"] <= 125.0


@pytest.mark.slow  # 2 minutes: 30 sessions through both cores, twice
def test_stream_intent_defaults_hold_the_wrong_episode_goal(tmp_path):
    """Issue 17's bar on all 30 sessions' continuous streams: myo8.yaml's defaults give at most
    2 wrong episodes a minute, from the old defaults' tens; the operator's own lag is reported."""
    r = evaluate(tmp_path, "stream")
    old, new = r["old_defaults"]["total"], r["new_defaults"]["total"]
    assert len(r["new_defaults"]["sessions"]) >= 29 and new["minutes"] > 45
    assert new["wrong_episodes_per_min"] <= 2.0 and old["wrong_episodes_per_min"] > 20, (old, new)
    assert new["wrong_commands_per_min"] < old["wrong_commands_per_min"] / 10
    assert 100 < r["operator_lag_ms"]["p50"] < 400 and r["operator_lag_ms"]["n"] >= 200
