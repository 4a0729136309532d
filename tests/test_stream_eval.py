"""`sleevelink dataset eval --protocol stream` (sleevelink/stream_eval.py): the wrong-command
figures on a continuous stream, by their definition on a scripted stream, and end to end on
the real sample the repo ships through the real sleeve and interpreter cores."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from interpreter.config import load_config
from protocol.messages import GestureDecision
from sleeve_edge.evaluation import StreamPart
from sleevelink import stream_eval as se

SAMPLE = Path(__file__).resolve().parent / "data" / "myo-sample"
MS = 1_000_000
FWD, LEFT = ("VJ", "forward"), ("VJ", "left")


def scripted(labels: list[int], cmds: list, step_ms: int = 25):
    """One part: a decision every step_ms with the given label at its end and the given command."""
    t0 = 1_000 * MS
    decisions = [GestureDecision(t_ns=t0 + (i + 1) * step_ms * MS) for i in range(len(labels))]
    lab = np.asarray(labels)
    changes = np.flatnonzero(np.diff(lab)) + 1
    # a label changes at the end of the first window that carries it (in the real stream: the window
    # whose last sample is the first one with the new label)
    onsets = [(t0 + (int(c) + 1) * step_ms * MS, int(lab[c - 1])) for c in changes]
    return se.Decisions("scripted", [(decisions, lab)], [onsets], step_ms), [cmds]


def test_wrong_commands_lag_episodes_latency_and_misses_follow_their_definition():
    expected = {0: None, 1: FWD, 2: LEFT}
    # rest; fist (1) from window 4; back to rest at 12; wrist flexion (2) at 20 (to 30)
    labels = [0] * 4 + [1] * 8 + [0] * 8 + [2] * 10
    cmds = ([None, LEFT, LEFT, None]                    # 2 wrong LEFTs in rest: one episode
            + [None, None, FWD, FWD, FWD, LEFT, FWD, FWD]  # first FWD 2 windows (50 ms) in; one wrong LEFT
            + [FWD, FWD, None, None, None, None, None, FWD]  # FWDs 0 and 25 ms after release: lag; 175 ms: ?
            + [None] * 4 + [LEFT] * 6)
    dec, issued = scripted(labels, cmds)
    r = se.score(dec, issued, expected, lag_ms=150.0)
    # wrong: 2 in the first rest, 1 LEFT inside the fist, the FWD 175 ms after the release
    assert r["wrong_commands"] == 4 and r["wrong_episodes"] == 3
    assert r["latencies_ms"] == [50.0, 100.0]
    assert r["gesture_windows"] == 18 and r["served_windows"] == 5 + 6
    assert se.score(dec, issued, expected, lag_ms=250.0)["wrong_commands"] == 3  # the late FWD is lag now
    s = se.summarise([r])
    assert s["missed_fraction"] == pytest.approx(1 - 11 / 18, abs=1e-4)
    assert s["wrong_commands_per_min"] == pytest.approx(4 / (30 * 25 / 60_000), rel=1e-3)


def test_a_stored_procedure_is_in_effect_from_the_window_that_sent_it():
    dec, issued = scripted([0, 1, 1, 1, 1], [None, None, ("SP", "u_turn"), None, None])
    r = se.score(dec, issued, {0: None, 1: ("SP", "u_turn")}, lag_ms=0.0)
    assert r["served_windows"] == 3 and r["wrong_commands"] == 0 and r["latencies_ms"] == [25.0]
    assert r["missed_onsets"] == 0


def test_command_identity_reads_direction_and_closure():
    assert se.command_identity("VJ", "drive", {"linear": -0.3, "angular": 0.0}) == ("VJ", "backward")
    assert se.command_identity("VJ", "drive", {"linear": 0.0, "angular": -1.0}) == ("VJ", "right")
    assert se.command_identity("VJ", "stop", {}) is None and se.command_identity("CTL", "renew", {}) is None
    assert se.command_identity("MM", "fingers", {"closure": [1, 0, 0, 0]}) == ("MM", "fingers", (1, 0, 0, 0))


def test_operator_lag_is_where_the_muscles_start():
    """Activity 200 ms after each gesture label (and one anticipated by 100 ms): the lags read back."""
    fs, rng = 200.0, np.random.default_rng(3)
    labels = np.zeros(2400, dtype=np.int64)
    x = rng.normal(0.0, 1.0, (2400, 8))
    for onset, lag, length in ((400, 40, 400), (1400, -20, 400)):  # samples: 200 ms late, 100 ms early
        labels[onset:onset + length] = 2
        x[onset + lag:onset + length + lag] *= 20.0
    lags = se.operator_lags_ms([StreamPart("2.txt", x, labels)], fs)
    assert lags == pytest.approx([200.0, -100.0], abs=30.0)  # within the 50 ms envelope's half width


@pytest.mark.slow
def test_stream_protocol_end_to_end_on_the_shipped_sample(tmp_path):
    from sleevelink.dataset import main

    out = tmp_path / "stream.json"
    assert main(["eval", str(SAMPLE), "--protocol", "stream", "--sessions", "1", "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    assert r["protocol"] == "stream" and r["set"] == "rover1" and r["robot"] == "rover1"
    for name in ("old_defaults", "new_defaults"):
        t = r[name]["total"]
        assert t["minutes"] > 0.2 and t["onset_latency_ms"]["n"] > 0
        assert 0.0 <= t["missed_fraction"] <= 1.0 and t["wrong_commands_per_min"] >= t["wrong_episodes_per_min"]
    shipped = load_config(se.MYO8_FILE)
    assert r["new_defaults"]["min_confidence"] == shipped.safety.min_confidence > 0.0 == r["old_defaults"]["min_confidence"]
    assert r["new_defaults"]["onset"] == f"{shipped.intent.onset_k} of {shipped.intent.onset_n}"
    old, new = r["old_defaults"]["total"], r["new_defaults"]["total"]
    assert new["wrong_commands_per_min"] < old["wrong_commands_per_min"] / 4, (old, new)  # on the sample too
    assert r["operator_lag_ms"]["n"] > 0
    assert main(["eval", str(tmp_path / "none"), "--protocol", "stream"]) == 2
