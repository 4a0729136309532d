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


def test_cv_leave_participants_out_chooses_on_the_others_alone(tmp_path, capsys):
    """Nested selection across people on the sample: one session copied under a second
    participant's id, so each participant's choice is made on the other's training split."""
    import json
    import shutil

    root = tmp_path / "data" / "_readings_right_hand"
    for sid in ("12345-1", "54321-1"):
        shutil.copytree(SAMPLE / "_readings_right_hand" / "12345-1", root / sid)
    shutil.copytree(SAMPLE / "_readings_right_hand" / "19999-2", root / "19999-2")  # cannot be cross-validated
    out = tmp_path / "cv.json"
    args = ["cv", str(tmp_path / "data"), "--candidates", "std:svm,logcorr,log_wl:svm", "--windows", "200/50,300/25",
            "--leave-participants-out", "--json", str(out)]
    assert dataset_main(args) == 0
    r = json.loads(out.read_text())
    assert r["left_out_for_delay"] == ["std:svm 300/25", "logcorr,log_wl:svm 300/25"]  # 150 ms > 125 ms
    assert any("19999-2 not cross-validated" in w for w in r["warnings"])
    cands = {f"{','.join(c['features'])}:{c['classifier']} {c['window_ms']:g}/{c['step_ms']:g}": c
             for c in r["candidates"]}
    lpo = r["leave_participants_out"]
    assert [f["participant"] for f in lpo["folds"]] == ["12345", "54321"]
    for fold, other in zip(lpo["folds"], ("54321-1", "12345-1")):
        assert fold["chosen"] == max(cands, key=lambda n: cands[n]["cv_per_session"][other])
    assert lpo["mean_accuracy"] == pytest.approx(sum(lpo["per_session"].values()) / 2)
    assert lpo["max_controller_delay_ms"] == 100.0
    assert lpo["defaults"]["settings"] == "logcorr,log_wl:svm 240/25" and lpo["defaults"]["mean_accuracy"] > 0.9
    assert "leave participants out" in capsys.readouterr().out
    bad = ["cv", str(tmp_path / "data"), "--windows", "400/25"]
    assert dataset_main(bad) == 2 and "no candidate within --max-delay-ms 125" in capsys.readouterr().err
