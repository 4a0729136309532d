from pathlib import Path

import numpy as np
import pytest

from sleeve_edge.dataset_cli import main as dataset_main
from sleeve_edge.sources.myo_readings import load_session, read_file, session_folders
from sleeve_edge.sources.recording import LoadError
from sleeve_edge.sources.reps import load_reps

SAMPLE = Path(__file__).resolve().parents[1] / "data" / "myo-sample"


def test_sample_session_segments_and_reps():
    s = load_session(SAMPLE / "_readings_right_hand" / "12345-1")
    assert s.fs == 200.0 and s.n_channels == 8
    flex = [seg for seg in s.segments if seg.label == 1]
    assert [seg.rep for seg in flex] == list(range(1, len(flex) + 1)) and len(flex) >= 5
    rest_file = [seg for seg in s.segments if seg.source.endswith("0.txt")]
    assert len(rest_file) == 1 and rest_file[0].stop - rest_file[0].start > 11000


def test_ragged_file_names_file_and_line_and_keeps_the_rest():
    warnings = []
    path = SAMPLE / "_readings_right_hand" / "19999-2" / "2.txt"
    data = read_file(path, warnings)
    assert len(data) == 1999 and data.shape[1] == 9
    assert len(warnings) == 1 and f"{path}:1322: 17 columns, expected 9" in warnings[0]


def test_empty_missing_and_unknown(tmp_path):
    with pytest.raises(LoadError, match="no such folder"):
        session_folders(tmp_path / "absent")
    (tmp_path / "s-1").mkdir()
    (tmp_path / "s-1" / "0.txt").write_text("")
    with pytest.raises(LoadError, match="empty file"):
        read_file(tmp_path / "s-1" / "0.txt", [])
    with pytest.raises(LoadError, match="no usable data"):
        load_session(tmp_path / "s-1")
    (tmp_path / "empty").mkdir()
    with pytest.raises(LoadError, match="no myo-readings session folders"):
        session_folders(tmp_path / "empty")


def test_reps_format(tmp_path):
    rng = np.random.default_rng(0)
    for rep in range(3):
        for c in range(2):
            np.savetxt(tmp_path / f"R_{rep}_C_{c}.csv", rng.standard_normal((300, 3)), delimiter=",")
    (tmp_path / "meta.json").write_text('{"fs": 500, "class_names": ["rest", "fist"]}')
    s = load_reps(tmp_path)
    assert s.fs == 500 and s.class_names == ("rest", "fist") and s.n_channels == 3
    assert sorted((seg.rep, seg.label) for seg in s.segments) == [(r, c) for r in range(3) for c in range(2)]


def test_cli_errors_are_one_line(tmp_path, capsys):
    assert dataset_main(["eval", str(tmp_path / "absent")]) == 2
    assert "no such folder" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        dataset_main(["eval", str(tmp_path), "--format", "csv-of-doom"])
    assert "invalid choice" in capsys.readouterr().err


def test_cli_eval_on_the_sample(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert dataset_main(["eval", str(SAMPLE), "--json", str(out)]) == 0
    import json
    r = json.loads(out.read_text())
    # 19999-2 here holds one gesture's first repetitions only: reported, not evaluated
    assert r["protocol"] == "within-session" and [s["id"] for s in r["sessions"]] == ["12345-1"]
    assert any("19999-2 not evaluated" in w for w in r["warnings"])
    assert r["sessions"][0]["accuracy"] > 0.9
    for key in ("mean_accuracy", "median_accuracy", "min_accuracy", "window_ms", "step_ms", "vote",
                "features", "classifier", "controller_delay_ms"):
        assert key in r
    # the settings' share of the delay (window/2 + vote); the compute part is a measurement
    # that moves with the machine, reported beside it
    assert r["controller_delay_ms"] - r["compute_ms_per_window"] <= 125.0 and r["compute_ms_per_window"] > 0
    assert any("1322" in w for w in r["warnings"])


def test_mcap_source_errors(tmp_path):
    from sleeve_edge.sources.live import McapSource

    with pytest.raises(LoadError, match="no such file"):
        McapSource(str(tmp_path / "absent.mcap"))
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file")
    with pytest.raises(LoadError, match="no sleeve emg messages .*not a valid MCAP"):
        McapSource(str(bad))
