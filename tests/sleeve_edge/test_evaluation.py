import json

import numpy as np
import pytest

from sleeve_edge.dataset_cli import main as dataset_main
from sleeve_edge.dataset_cli import parse_candidates
from sleeve_edge.evaluation import myo_split, reps_split, returning_split, splits, training_folds
from sleeve_edge.settings import DEFAULTS, RETURNING
from sleeve_edge.sources.recording import Session


def fake_myo_session(sid="p1-1", reps=6, seg=400, seed=0):
    """8 channels at 200 Hz: 0.txt rest, 1.txt and 2.txt alternating rest / gesture."""
    rng = np.random.default_rng(seed)
    s = Session(sid, 200.0, ("rest", "a", "b"))
    s.add("/x/0.txt", rng.standard_normal((reps * 2 * seg, 8)).astype(np.float32), np.zeros(reps * 2 * seg, int), 3)
    for g in (1, 2):
        labels = np.tile(np.repeat([0, g], seg), reps)
        x = rng.standard_normal((len(labels), 8)) * np.where(labels[:, None] == g, 1 + 4 * (np.arange(8) == g), 1)
        s.add(f"/x/{g}.txt", x.astype(np.float32), labels, 3)
    return s


def test_reference_split():
    s = fake_myo_session()
    sig = dict(s.signals)
    tr, te = myo_split(s, sig, one_shot=False)
    assert sorted(lab for _, lab in tr) == [0] + [1] * 4 + [2] * 4
    assert sorted(lab for _, lab in te) == [0] + [1] * 2 + [2] * 2
    rest_tr = [x for x, lab in tr if lab == 0][0]
    assert len(rest_tr) == round(len(sig["/x/0.txt"]) * 2 / 3)
    tr1, te1 = myo_split(s, sig, one_shot=True)
    assert sorted(lab for _, lab in tr1) == [0, 1, 2]
    assert len([x for x, lab in tr1 if lab == 0][0]) == 400  # 2 s at 200 Hz
    assert [len(x) for x, _ in te1] == [len(x) for x, _ in te]


def test_cross_session_trains_on_the_participants_other_sessions():
    ss = [fake_myo_session("p1-1", seed=1), fake_myo_session("p1-2", seed=2), fake_myo_session("p2-1", seed=3)]
    out = list(splits(ss, "cross-session", DEFAULTS, "myo"))
    assert [s.id for s, _, _ in out] == ["p1-1", "p1-2"]  # p2 has one session only
    own = myo_split(ss[1], ss[1].signals, False)[0]
    assert len(out[0][1]) == len(own)


def test_training_folds_never_mix_repetitions():
    s = fake_myo_session()
    tr, _ = myo_split(s, s.signals, False)
    folds = training_folds(tr)
    assert len(folds) == 4
    for ftr, fte in folds:
        held = {id(x) for x, _ in fte}
        assert not held & {id(x) for x, _ in ftr}
        assert sorted({lab for _, lab in fte}) == [0, 1, 2]


def test_reps_split_by_train_reps():
    s = Session("r", 1000.0, ("a", "b"))
    for rep in (1, 2, 3):
        for c in (0, 1):
            s.add(f"R_{rep}_C_{c}.csv", np.zeros((3000, 2), np.float32), np.full(3000, c), 2)
            s.segments[-1].rep = rep
    tr, te = reps_split(s, s.signals, False, (1, 2))
    assert (len(tr), len(te)) == (4, 2)
    tr1, _ = reps_split(s, s.signals, True, (1, 2))
    assert [len(x) for x, _ in tr1] == [2000, 2000]


def test_candidates_parse():
    assert parse_candidates("std:svm,logcorr,log_wl:lda") == [("std", "svm"), ("logcorr,log_wl", "lda")]
    with pytest.raises(ValueError):
        parse_candidates("std")


def test_eval_reps_folder_end_to_end(tmp_path):
    rng = np.random.default_rng(0)
    for rep in range(4):
        for c in range(3):
            x = rng.standard_normal((1500, 4)) * (1 + 3 * (np.arange(4) == c))
            np.savetxt(tmp_path / f"R_{rep}_C_{c}.csv", x, delimiter=",", fmt="%.4f")
    (tmp_path / "meta.json").write_text(json.dumps({"fs": 1000, "class_names": ["rest", "x", "y"]}))
    out = tmp_path / "r.json"
    assert dataset_main(["eval", str(tmp_path), "--format", "reps", "--train-reps", "0,1,2", "--peers",
                         "--vote", "3", "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    assert r["vote"] == 3 and r["mean_accuracy"] > 0.95
    assert r["controller_delay_ms"] == pytest.approx(120 + 25 + r["compute_ms_per_window"])
    assert [p["name"] for p in r["peers"]] == ["seed000_std_svm_200_50", "seed000_std_svm_500_100",
                                               "libemg_hudgins_lda_200", "seed003_l1_mav"]


def test_onset_detection_drops_the_quiet_start_of_an_example():
    from sleeve_edge.training import featurise, skip_before_onset

    rng = np.random.default_rng(0)
    rest = rng.standard_normal((2000, 4))
    gesture = np.concatenate((rng.standard_normal((500, 4)), 5 * rng.standard_normal((1500, 4))))
    s = DEFAULTS.with_(onset_detect=True)
    # 240 ms windows every 25 ms at 1 kHz: the first window reaching the active part starts near 260 ms
    first = skip_before_onset(gesture, 1000.0, s, threshold=np.log(1.5))
    assert 10 <= first <= 12
    X_on, y_on = featurise([(rest, 0), (gesture, 1)], 1000.0, s)
    X_off, y_off = featurise([(rest, 0), (gesture, 1)], 1000.0, DEFAULTS)
    assert (y_off == 1).sum() - (y_on == 1).sum() == first and (y_on == 0).sum() == (y_off == 0).sum()


def test_returning_split_stays_inside_the_training_part():
    s = fake_myo_session()
    tr, te = myo_split(s, s.signals, False)
    new, held = returning_split(s, s.signals, 1)
    assert sorted(lab for _, lab in new) == [0, 1, 2] and sorted(lab for _, lab in held) == [0] + [1] * 3 + [2] * 3
    rest = s.signals["/x/0.txt"]
    cut = round(len(rest) * 2 / 3)
    assert [len(x) for x, lab in new if lab == 0] == [round(cut / 4)]
    assert [len(x) for x, lab in held if lab == 0] == [cut - round(cut / 4)]
    assert not any(np.shares_memory(x, t) for x, _ in new + held for t, _ in te)  # none of the test part
    assert sum(len(x) for x, _ in new + held) == sum(len(x) for x, _ in tr)


def test_returning_split_rotates_the_new_repetition():
    s = fake_myo_session()
    tr, te = myo_split(s, s.signals, False)
    rest = s.signals["/x/0.txt"]
    cut = round(len(rest) * 2 / 3)
    assert [(len(x), lab) for x, lab in returning_split(s, s.signals, 1, 1)[0]] == \
        [(len(x), lab) for x, lab in returning_split(s, s.signals, 1)[0]]
    gesture_starts = {lab: [seg.start for seg in s.segments if seg.label == lab and seg.rep <= 4] for lab in (1, 2)}
    for first in (2, 3, 4):
        new, held = returning_split(s, s.signals, 1, first)
        assert sorted(lab for _, lab in new) == [0, 1, 2]
        # the new gesture parts are repetition ``first``, the held ones the three others
        for lab in (1, 2):
            src = s.signals[f"/x/{lab}.txt"]
            start = gesture_starts[lab][first - 1]
            assert np.shares_memory([x for x, c in new if c == lab][0], src[start:start + 1])
        # rest: the first-th quarter of the rest file's training part new, the quarters before and after held
        assert [len(x) for x, lab in new if lab == 0] == [round(cut * first / 4) - round(cut * (first - 1) / 4)]
        assert sum(len(x) for x, lab in held if lab == 0) == cut - len([x for x, lab in new if lab == 0][0])
        assert len([x for x, lab in held if lab == 0]) == (1 if first == 4 else 2)
        assert not any(np.shares_memory(x, t) for x, _ in new + held for t, _ in te)
        assert not any(np.shares_memory(x, h) for x, _ in new for h, _ in held)
        assert sum(len(x) for x, _ in new + held) == sum(len(x) for x, _ in tr)
    with pytest.raises(ValueError, match="training repetitions are 1..4"):
        returning_split(s, s.signals, 2, 4)


def test_cv_scores_the_adaptations_on_training_parts(tmp_path, monkeypatch, capsys):
    ss = [fake_myo_session("p1-1", seed=1), fake_myo_session("p1-2", seed=2)]
    monkeypatch.setattr("sleeve_edge.dataset_cli.load_sessions", lambda path, fmt, warnings: ss)
    out = tmp_path / "cv.json"
    assert dataset_main(["cv", str(tmp_path), "--adapt-reps", "1", "--adapt", "class-shifted,pooled",
                         "--class-shifts", "0.25,0.5", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["candidates"]
    assert [(r["adapt"], r["class_shift"]) for r in rows] == [("class-shifted", 0.25), ("class-shifted", 0.5),
                                                            ("pooled", None)]
    assert all(set(r["inner_per_session"]) == {"p1-1", "p1-2"} and 0 <= r["inner_mean_accuracy"] <= 1 for r in rows)
    assert "class-shifted lambda 0.25" in capsys.readouterr().out
    assert dataset_main(["cv", str(tmp_path), "--adapt-reps", "4"]) == 2
    assert "--adapt-reps 4: 1 to 3" in capsys.readouterr().err
    # what chooses among pipelines has no meaning here: refused by name, not ignored
    assert dataset_main(["cv", str(tmp_path), "--adapt-reps", "1", "--windows", "200/25",
                         "--leave-participants-out"]) == 2
    assert "--windows, --leave-participants-out does not apply" in capsys.readouterr().err


def test_cv_scores_the_returning_users_feature_sets(tmp_path, monkeypatch, capsys):
    ss = [fake_myo_session("p1-1", seed=1), fake_myo_session("p1-2", seed=2)]
    monkeypatch.setattr("sleeve_edge.dataset_cli.load_sessions", lambda path, fmt, warnings: ss)
    out = tmp_path / "cv.json"
    assert dataset_main(["cv", str(tmp_path), "--adapt-reps", "1", "--adapt", "pooled", "--json", str(out)]) == 0
    assert [r["features"] for r in json.loads(out.read_text())["candidates"]] == [list(RETURNING.features)]
    assert dataset_main(["cv", str(tmp_path), "--adapt-reps", "1", "--adapt", "pooled",
                         "--adapt-features", "logcorr,log_wl;std", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["candidates"]
    assert [r["features"] for r in rows] == [["logcorr", "log_wl"], ["std"]]
    # each set is scored with its own features, so the two sets' figures differ
    assert rows[0]["inner_mean_accuracy"] != rows[1]["inner_mean_accuracy"]
    assert "logcorr,log_wl pooled" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        dataset_main(["cv", str(tmp_path), "--adapt-reps", "1", "--adapt-features", "logcov;bogus"])
    assert "features: unknown bogus" in capsys.readouterr().err


def test_eval_adapt_reps_uses_the_returning_users_pipeline(tmp_path, monkeypatch):
    ss = [fake_myo_session("p1-1", seed=1), fake_myo_session("p1-2", seed=2)]
    monkeypatch.setattr("sleeve_edge.dataset_cli.load_sessions", lambda path, fmt, warnings: ss)
    out = tmp_path / "eval.json"
    assert dataset_main(["eval", str(tmp_path), "--protocol", "cross-session", "--adapt-reps", "1",
                         "--json", str(out)]) == 0
    assert json.loads(out.read_text())["features"] == list(RETURNING.features) != list(DEFAULTS.features)
    assert dataset_main(["eval", str(tmp_path), "--protocol", "cross-session", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["features"] == list(DEFAULTS.features)


def test_cv_adapt_folds_averages_over_rotated_new_repetitions(tmp_path, monkeypatch, capsys):
    ss = [fake_myo_session("p1-1", seed=1), fake_myo_session("p1-2", seed=2)]
    monkeypatch.setattr("sleeve_edge.dataset_cli.load_sessions", lambda path, fmt, warnings: ss)
    out = tmp_path / "cv.json"
    assert dataset_main(["cv", str(tmp_path), "--adapt-reps", "1", "--adapt", "pooled", "--adapt-folds", "3",
                         "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    row = doc["candidates"][0]
    assert doc["adapt_folds"] == 3 and set(row["inner_per_fold"]) == {"1", "2", "3"}
    assert row["inner_mean_accuracy"] == pytest.approx(sum(row["inner_per_fold"].values()) / 3)
    assert row["inner_mean_accuracy"] == pytest.approx(sum(row["inner_per_session"].values()) / 2)
    assert "x 3 folds" in capsys.readouterr().out
    assert dataset_main(["cv", str(tmp_path), "--adapt-reps", "1", "--adapt", "pooled", "--json", str(out)]) == 0
    assert set(json.loads(out.read_text())["candidates"][0]["inner_per_fold"]) == {"1"}
    assert dataset_main(["cv", str(tmp_path), "--adapt-reps", "2", "--adapt-folds", "4"]) == 2
    assert "--adapt-folds: fold 4 with --adapt-reps 2: folds 1 to 3" in capsys.readouterr().err
    assert dataset_main(["cv", str(tmp_path), "--adapt-reps", "4", "--adapt-folds", "2"]) == 2
    assert "--adapt-reps 4: 1 to 3" in capsys.readouterr().err
