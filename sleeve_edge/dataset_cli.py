"""`sleevelink dataset eval PATH`: offline accuracy on recorded sessions, beside the peer pipelines.

With no settings flags it evaluates exactly the live agent's defaults
(settings.DEFAULTS; settings.ONE_SHOT for --protocol one-shot, as
`calibrate --one-shot`; settings.RETURNING with --adapt-reps, as `calibrate
--adapt`). ``--peers`` adds, on the same data and split, seed 000's pipeline
(per-channel std + RBF SVM at 200/50 and 500/100 ms), LibEMG's default
(Hudgins time-domain features + LDA, 200 ms windows) and seed 003's one-shot
L1 template on MAV.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path
from typing import Any

from tqdm import tqdm

from runtime.json_file import json_out, write_json

from . import model_store
from .adaptation import CLASS_SHIFT, STEPS
from .adaptation import METHODS as ADAPT_METHODS
from .calibration import emg_levels
from .evaluation import (
    PROTOCOLS,
    adapt_splits,
    compute_ms_per_window,
    evaluate_adapted,
    evaluate_split,
    participant,
    score,
    splits,
    training_folds,
)
from .features import resolve
from .settings import DEFAULTS, RETURNING, Settings, defaults_for
from .sim_eval import SIX, held_out_accuracy
from .sources.myo_readings import load_session, session_folders
from .sources.recording import LoadError, Session
from .sources.reps import load_reps
from .training import train

FORMATS = ("myo-readings", "reps")
_PEER = dict(vote=1, reject_threshold=0.0, onset_detect=False)
PEERS = {
    "seed000_std_svm_200_50": dict(window_ms=200.0, step_ms=50.0, features=("std",), classifier="svm", **_PEER),
    "seed000_std_svm_500_100": dict(window_ms=500.0, step_ms=100.0, features=("std",), classifier="svm", **_PEER),
    "libemg_hudgins_lda_200": dict(window_ms=200.0, step_ms=50.0, features=("mav", "zc", "ssc", "wl"),
                                   classifier="lda", **_PEER),
    # seed 003 decides at 50 Hz from per-channel averages of the rectified signal
    "seed003_l1_mav": dict(window_ms=200.0, step_ms=20.0, features=("mav",), classifier="l1", **_PEER),
}


CV_CANDIDATES = ("std:svm,hudgins:lda,logtd:svm,logtd:lda,log_rms,log_wl:svm,logcov:svm,logcov:lda,"
                 "logcov,log_wl:svm,logcov,log_wl:lda,logcorr,log_wl:svm,logcorr,log_wl:lda")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sleevelink dataset", description="offline evaluation on recorded EMG datasets")
    sub = p.add_subparsers(dest="action", required=True)
    e = sub.add_parser("eval", help="evaluate a pipeline with the dataset's reference split")
    e.add_argument("path", type=Path, help="dataset folder")
    e.add_argument("--format", choices=FORMATS, default="myo-readings")
    e.add_argument("--protocol", choices=PROTOCOLS, default="within-session",
                   help="the split; `sleevelink dataset eval PATH --protocol stream` (with the interpreter) "
                        "has its own options: see its --help")
    e.add_argument("--train-reps", default="1,2,3", help="reps format: training repetitions, e.g. 1,2,3")
    e.add_argument("--adapt-reps", type=int, metavar="K",
                   help="cross-session: also train on the new session's first K repetitions (a returning user)")
    e.add_argument("--adapt", choices=ADAPT_METHODS, default=ADAPT_METHODS[0],
                   help="with --adapt-reps: class-conditional alignment with the earlier classes moved halfway "
                        "to the new ones (default), class-conditional alignment alone, per-session alignment "
                        "alone, or plain pooling (sleeve_edge/adaptation.py); chosen by `dataset cv --adapt-reps`")
    e.add_argument("--window-ms", type=float)
    e.add_argument("--step-ms", type=float)
    e.add_argument("--features", help="a feature set name or comma-separated feature names")
    e.add_argument("--classifier", choices=("svm", "lda", "l1"))
    e.add_argument("--vote", type=int)
    e.add_argument("--reject-threshold", type=float)
    e.add_argument("--peers", action="store_true", help="also evaluate seed 000's and LibEMG's pipelines")
    e.add_argument("--json", type=json_out, metavar="OUT", help="write the results as JSON")
    t = sub.add_parser("train", help="train the live defaults on a session's training part (or all of PATH) "
                                     "and write a model file the sleeve agent uses (`sleeve --model`)")
    t.add_argument("path", type=Path, help="dataset folder or one session's folder")
    t.add_argument("--format", choices=FORMATS, default="myo-readings")
    t.add_argument("--session", help="train on this session's training part (its id, e.g. 12345-1); "
                                     "default: every part of every session in PATH")
    t.add_argument("--train-reps", default="1,2,3", help="reps format: training repetitions, e.g. 1,2,3")
    t.add_argument("--out", type=Path, required=True, help="MODEL.json (a MODEL.npz is written beside it)")
    c = sub.add_parser("cv", help="choose settings by cross-validation inside the training split only")
    c.add_argument("path", type=Path)
    c.add_argument("--format", choices=FORMATS, default="myo-readings")
    c.add_argument("--train-reps", default="1,2,3")
    c.add_argument("--window-ms", type=float)
    c.add_argument("--step-ms", type=float)
    c.add_argument("--candidates", default=CV_CANDIDATES,
                   help="FEATURES:CLASSIFIER entries separated by commas (features may hold commas)")
    c.add_argument("--windows", type=parse_windows, metavar="W/S[,W/S]",
                   help="window/step pairs in ms to try with every candidate, e.g. 200/25,240/25 "
                        "(default: --window-ms / --step-ms, else the defaults')")
    c.add_argument("--max-delay-ms", type=float, default=125.0,
                   help="leave out settings whose controller delay (window/2 + vote) exceeds this")
    c.add_argument("--leave-participants-out", action="store_true",
                   help="nested: for each participant, choose the candidate on the other participants' "
                        "training splits alone, then test it on this participant's test parts")
    c.add_argument("--adapt-reps", type=int, metavar="K",
                   help="instead: score a returning user's adaptations (cross-session, K new repetitions) "
                        "inside the training parts alone: repetitions 1..K are the new ones, the rest held out")
    c.add_argument("--adapt-folds", type=int, default=1, metavar="N",
                   help="with --adapt-reps: N folds, fold f taking repetitions f..f+K-1 as the new ones; each "
                        "candidate's inner mean is over folds and sessions (default 1: repetitions 1..K)")
    c.add_argument("--adapt", default=",".join(ADAPT_METHODS), metavar="METHOD[,METHOD]",
                   help=f"with --adapt-reps: the methods to score (default: all; {', '.join(ADAPT_METHODS)})")
    c.add_argument("--class-shifts", type=parse_floats, default=[CLASS_SHIFT], metavar="L[,L]",
                   help=f"with --adapt-reps: class-shifted's shares of the way to try (default {CLASS_SHIFT:g})")
    c.add_argument("--adapt-features", type=parse_feature_sets, default=[RETURNING.features], metavar="SET[;SET]",
                   help="with --adapt-reps: the feature sets to score, each a set name or comma-separated "
                        f"feature names, sets separated by ';' (default: {','.join(RETURNING.features)})")
    c.add_argument("--json", type=json_out, metavar="OUT")
    m = sub.add_parser("sim", help="held-out accuracy on the simulated sleeve (16 gestures and a 6-gesture subset)")
    m.add_argument("--seeds", type=int, default=3, help="independent simulated sessions")
    m.add_argument("--json", type=json_out, metavar="OUT")
    return p


def load_sessions(path: Path, fmt: str, warnings: list[str]) -> list[Session]:
    if fmt == "reps":
        if not path.is_dir():
            raise LoadError(f"{path}: no such folder")
        folders = sorted(p for p in path.iterdir() if p.is_dir() and any(p.glob("R_*_C_*.csv")))
        folders = folders or [path]
        loader = load_reps
    else:
        folders = session_folders(path)
        loader = load_session
    return load_folders(path, folders, loader, warnings)


def load_folders(path: Path, folders: list[Path], loader, warnings: list[str]) -> list[Session]:
    """Each folder's session; one that cannot be read is skipped with its reason in ``warnings``."""
    sessions = []
    for f in tqdm(folders, desc="loading", unit="session", file=sys.stderr, leave=False):
        try:
            sessions.append(loader(f))
        except LoadError as e:
            warnings.append(f"{e}; session skipped")
    for s in sessions:
        warnings.extend(s.warnings)
    if not sessions:
        raise LoadError(f"{path}: no usable session ({'; '.join(warnings[:3])})")
    return sessions


def run(sessions: list[Session], protocol: str, s: Settings, fmt: str, train_reps: tuple[int, ...],
        name: str, warnings: list[str], adapt: tuple[int, str] | None = None) -> dict[str, Any]:
    rows, model = [], None
    if adapt:
        todo = [(sess, (lambda a=(sess, old, new, te): evaluate_adapted(*a, s, adapt[1])))
                for sess, old, new, te in adapt_splits(sessions, s, fmt, adapt[0])]
    else:
        todo = [(sess, (lambda a=(sess, tr, te): evaluate_split(*a, s)))
                for sess, tr, te in splits(sessions, protocol, s, fmt, train_reps)]
    for sess, evaluate in tqdm(todo, desc=name, unit="session", file=sys.stderr):
        try:
            res, m = evaluate()
        except ValueError as e:
            warnings.append(f"session {sess.id} not evaluated ({name}): {e}")
            continue
        if res.n_test_windows == 0:
            warnings.append(f"session {sess.id} not evaluated ({name}): no test window")
            continue
        model = model or (m, sess)
        rows.append({"id": res.id, "accuracy": res.accuracy, "n_test_windows": res.n_test_windows,
                     "n_train_windows": res.n_train_windows,
                     **{k: v for k, v in res.metrics.items() if k not in ("accuracy", "n_decisions")}})
    if not rows:
        raise LoadError(f"no session could be evaluated ({'; '.join(warnings[-3:])})")
    accs = [r["accuracy"] for r in rows]
    m, sess = model
    compute = compute_ms_per_window(m, next(iter(sess.signals.values())))
    return {
        "name": name, "protocol": protocol, "sessions": rows,
        "adapt_reps": adapt[0] if adapt else None, "adapt": adapt[1] if adapt else None,
        "mean_accuracy": statistics.fmean(accs), "median_accuracy": statistics.median(accs),
        "min_accuracy": min(accs), "window_ms": s.window_ms, "step_ms": s.step_ms, "vote": s.vote,
        "features": list(s.features), "classifier": s.classifier, "reject_threshold": s.reject_threshold,
        "onset_detect": s.onset_detect,
        "compute_ms_per_window": compute, "controller_delay_ms": s.delay_ms(compute),
        # the field's metrics (metrics.py), each the mean over the sessions
        **{k: statistics.fmean(r[k] for r in rows) for k in ("active_error_rate", "instability", "rejection_rate")},
        "f1_per_class": {c: statistics.fmean(r["f1_per_class"][c] for r in rows if c in r["f1_per_class"])
                         for c in dict.fromkeys(c for r in rows for c in r["f1_per_class"])},
    }


def print_table(results: list[dict[str, Any]]) -> None:
    names = [r["name"] for r in results]
    print(f"{'session':<12}" + "".join(f"{n[:24]:>26}" for n in names))
    ids = [row["id"] for row in results[0]["sessions"]]
    for i, sid in enumerate(ids):
        print(f"{sid:<12}" + "".join(f"{r['sessions'][i]['accuracy'] * 100:>25.2f}%" for r in results))
    for key in ("mean_accuracy", "median_accuracy", "min_accuracy"):
        print(f"{key.split('_')[0]:<12}" + "".join(f"{r[key] * 100:>25.2f}%" for r in results))
    print(f"{'delay ms':<12}" + "".join(f"{r['controller_delay_ms']:>26.1f}" for r in results))


def parse_candidates(text: str) -> list[tuple[str, str]]:
    """'a,b:svm,c:lda' -> [('a,b', 'svm'), ('c', 'lda')]: a classifier name ends each entry."""
    out, feats = [], []
    for tok in text.split(","):
        name, _, clf = tok.partition(":")
        feats.append(name)
        if clf:
            out.append((",".join(feats), clf))
            feats = []
    if feats or not out:
        raise ValueError(f"candidates {text!r}: each entry must end with :svm, :lda or :l1")
    return out


def parse_floats(text: str) -> list[float]:
    """'0.25,0.5' -> [0.25, 0.5], each in 0..1."""
    try:
        out = [float(tok) for tok in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected numbers separated by commas, e.g. 0.25,0.5") from None
    if not all(0.0 <= v <= 1.0 for v in out):
        raise argparse.ArgumentTypeError(f"{text!r}: each share must be in 0..1")
    return out


def parse_feature_sets(text: str) -> list[tuple[str, ...]]:
    """'logcorr,log_wl;logcov,log_wl' -> [('logcorr', 'log_wl'), ('logcov', 'log_wl')]."""
    try:
        return [resolve(tok) for tok in text.split(";")]
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def parse_windows(text: str) -> list[tuple[float, float]]:
    """'200/25,240/25' -> [(200.0, 25.0), (240.0, 25.0)]."""
    out = []
    for tok in text.split(","):
        w, sep, st = tok.partition("/")
        try:
            out.append((float(w), float(st)))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{tok!r}: expected WINDOW_MS/STEP_MS, e.g. 240/25") from None
        if not sep or min(out[-1]) <= 0:
            raise argparse.ArgumentTypeError(f"{tok!r}: expected positive WINDOW_MS/STEP_MS, e.g. 240/25")
    return out


def candidate_name(s: Settings) -> str:
    return f"{','.join(s.features)}:{s.classifier} {s.window_ms:g}/{s.step_ms:g}"


# what `cv` tries across pipelines; with --adapt-reps it scores adaptations of the returning user's instead
PIPELINE_CHOICES = ("candidates", "windows", "window_ms", "step_ms", "leave_participants_out")


def adapt_cv_main(args: argparse.Namespace) -> int:
    """Each adaptation scored by the inner returning-user protocol (evaluation.returning_split)."""
    try:
        if given := [k for k in PIPELINE_CHOICES if getattr(args, k) not in (None, False, CV_CANDIDATES)]:
            raise ValueError(f"--adapt-reps scores adaptations of the returning user's pipeline; "
                             f"{', '.join('--' + k.replace('_', '-') for k in given)} does not apply")
        methods = [m.strip() for m in args.adapt.split(",") if m.strip()]
        unknown = [m for m in methods if m not in ADAPT_METHODS]
        if unknown or not methods:
            raise ValueError(f"--adapt {args.adapt!r}: choose from {', '.join(ADAPT_METHODS)}")
        cands = [(f, m, lam) for f in args.adapt_features for m in methods
                 for lam in (args.class_shifts if "class_shift" in STEPS[m] else [None])]
        warnings: list[str] = []
        sessions = load_sessions(args.path, args.format, warnings)
        fmt = "reps" if args.format == "reps" else "myo"
        folds = range(1, args.adapt_folds + 1)
        todo = [(f, *split) for f in folds
                for split in adapt_splits(sessions, RETURNING, fmt, args.adapt_reps, inner=True, fold=f)]
    except (ValueError, LoadError) as e:
        print(f"sleevelink dataset cv: {e}", file=sys.stderr)
        return 2
    per = {c: {f: {} for f in folds} for c in cands}
    for fold, sess, earlier, new, held in tqdm(todo, desc="returning user, inner", unit="session", file=sys.stderr):
        for feats, method, lam in cands:
            try:
                res, _ = evaluate_adapted(sess, earlier, new, held, RETURNING.with_(features=feats), method,
                                          CLASS_SHIFT if lam is None else lam)
            except ValueError as e:
                warnings.append(f"session {sess.id} not scored ({','.join(feats)} {method}, fold {fold}): {e}")
                continue
            if res.n_test_windows:
                per[(feats, method, lam)][fold][sess.id] = res.accuracy
    # a candidate's inner mean is over every (fold, session) it scored; per session, its mean over folds
    rows = [{"features": list(f), "adapt": m, "class_shift": lam,
             "inner_mean_accuracy": statistics.fmean(a for v in byfold.values() for a in v.values()),
             "inner_per_session": {sid: statistics.fmean(v[sid] for v in byfold.values() if sid in v)
                                   for sid in dict.fromkeys(sid for v in byfold.values() for sid in v)},
             "inner_per_fold": {str(f): statistics.fmean(v.values()) for f, v in byfold.items() if v}}
            for (f, m, lam), byfold in per.items() if any(byfold.values())]
    if not rows:
        print(f"sleevelink dataset cv: no session could be scored ({'; '.join(warnings[-3:])})", file=sys.stderr)
        return 2
    width = 32 + (max(len(",".join(f)) for f in args.adapt_features) + 1 if len(args.adapt_features) > 1 else 0)
    for r in rows:
        name = (f"{','.join(r['features'])} " if len(args.adapt_features) > 1 else "") + r["adapt"] + (
            f" lambda {r['class_shift']:g}" if r["class_shift"] is not None else "")
        by_fold = ("  (" + ", ".join(f"repetition {f}: {a * 100:.2f}%" for f, a in r["inner_per_fold"].items())
                   + ")") if len(folds) > 1 else ""
        print(f"{name:<{width}} inner mean {r['inner_mean_accuracy'] * 100:6.2f}% over {len(r['inner_per_session'])} "
              f"sessions" + (f" x {len(r['inner_per_fold'])} folds" if len(folds) > 1 else "") + by_fold, flush=True)
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    if args.json:
        write_json(args.json, {"adapt_reps": args.adapt_reps, "adapt_folds": args.adapt_folds,
                               "protocol": "inner returning user (training parts)",
                               "candidates": rows, "warnings": warnings})
    return 0


def cv_main(args: argparse.Namespace) -> int:
    if args.adapt_reps is not None:
        return adapt_cv_main(args)
    try:
        windows = args.windows or [(args.window_ms or DEFAULTS.window_ms, args.step_ms or DEFAULTS.step_ms)]
        cands = [DEFAULTS.with_(window_ms=w, step_ms=st, features=f, classifier=c)
                 for f, c in parse_candidates(args.candidates) for w, st in windows]
        too_slow = [candidate_name(s) for s in cands if s.delay_ms() > args.max_delay_ms]
        cands = [s for s in cands if s.delay_ms() <= args.max_delay_ms]
        if not cands:
            raise ValueError(f"no candidate within --max-delay-ms {args.max_delay_ms:g} ({', '.join(too_slow)})")
        train_reps = tuple(int(x) for x in args.train_reps.split(",") if x.strip())
        warnings: list[str] = []
        sessions = load_sessions(args.path, args.format, warnings)
    except (ValueError, LoadError) as e:
        print(f"sleevelink dataset cv: {e}", file=sys.stderr)
        return 2
    fmt = "reps" if args.format == "reps" else "myo"
    rows = []
    for s in cands:
        name = candidate_name(s)
        per_session = {}
        for sess, tr, _te in tqdm(list(splits(sessions, "within-session", s, fmt, train_reps)), desc=name,
                                  unit="session", file=sys.stderr):
            correct = total = 0
            try:
                for ftr, fte in training_folds(tr):
                    c, t = score(train(ftr, sess.fs, sess.n_channels, sess.class_names, s), fte)
                    correct, total = correct + c, total + t
            except ValueError as e:
                total, why = 0, str(e)
            else:
                why = "no validation window"
            if total == 0:
                warnings.append(f"session {sess.id} not cross-validated ({name}): {why}")
                continue
            per_session[sess.id] = correct / total
        if not per_session:
            print(f"sleevelink dataset cv: no session could be cross-validated ({warnings[-1]})", file=sys.stderr)
            return 2
        rows.append({"features": list(s.features), "classifier": s.classifier, "window_ms": s.window_ms,
                     "step_ms": s.step_ms, "controller_delay_ms": s.delay_ms(),
                     "cv_mean_accuracy": statistics.fmean(per_session.values()), "cv_per_session": per_session})
        print(f"{name:<48} cv mean {rows[-1]['cv_mean_accuracy'] * 100:6.2f}%", flush=True)
    out: dict[str, Any] = {"candidates": rows, "left_out_for_delay": too_slow, "warnings": warnings}
    if args.leave_participants_out:
        scored = set.intersection(*(set(r["cv_per_session"]) for r in rows))
        try:
            out["leave_participants_out"] = leave_participants_out([x for x in sessions if x.id in scored], cands, rows,
                                                                   fmt, train_reps)
        except LoadError as e:
            print(f"sleevelink dataset cv: {e}", file=sys.stderr)
            return 2
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    if args.json:
        write_json(args.json, out)
    return 0


def leave_participants_out(sessions: list[Session], cands: list[Settings], rows: list[dict], fmt: str,
                           train_reps: tuple[int, ...]) -> dict[str, Any]:
    """Nested selection across people: each participant's sessions are tested with the candidate
    whose cross-validation inside the *other* participants' training splits is best, so neither
    these people nor any test part chose it. Beside it, on the same test parts: the defaults, and
    the candidate chosen on every participant's training splits (the usual, non-nested choice)."""
    people = sorted({participant(sess.id) for sess in sessions})
    if len(people) < 2:
        raise LoadError("--leave-participants-out needs sessions of at least two participants")
    tested: dict[tuple[int, str], float] = {}

    def test(i: int, sess: Session, s: Settings) -> float:
        if (i, sess.id) not in tested:
            _s, tr, te = next(x for x in splits([sess], "within-session", s, fmt, train_reps))
            tested[(i, sess.id)] = evaluate_split(sess, tr, te, s)[0].accuracy
        return tested[(i, sess.id)]

    def best(ids: set[str]) -> int:
        return max(range(len(rows)), key=lambda i: statistics.fmean(rows[i]["cv_per_session"][k] for k in ids))

    all_ids = {sess.id for sess in sessions}
    usual = best(all_ids)
    cands = cands if DEFAULTS in cands else [*cands, DEFAULTS]  # the defaults are tested, never chosen, if not a candidate
    default = cands.index(DEFAULTS)
    folds, per_session, chosen_ever = [], {}, set()
    for person in tqdm(people, desc="leave participants out", unit="participant", file=sys.stderr):
        mine = [sess for sess in sessions if participant(sess.id) == person]
        chosen = best(all_ids - {sess.id for sess in mine})
        chosen_ever.add(chosen)
        accs = {sess.id: test(chosen, sess, cands[chosen]) for sess in mine}
        per_session.update(accs)
        folds.append({"participant": person, "chosen": candidate_name(cands[chosen]),
                      "test_accuracy": statistics.fmean(accs.values())})
        print(f"participant {person:<8} chose {candidate_name(cands[chosen]):<44} "
              f"test {folds[-1]['test_accuracy'] * 100:6.2f}%", flush=True)

    def figure(i: int) -> dict[str, Any]:
        accs = [test(i, sess, cands[i]) for sess in sessions]
        return {"settings": candidate_name(cands[i]), "controller_delay_ms": cands[i].delay_ms(),
                "mean_accuracy": statistics.fmean(accs), "min_accuracy": min(accs)}

    result = {"folds": folds, "mean_accuracy": statistics.fmean(per_session.values()),
              "min_accuracy": min(per_session.values()), "per_session": per_session,
              "max_controller_delay_ms": max(cands[i].delay_ms() for i in chosen_ever),
              "chosen_on_everyone": figure(usual), "defaults": figure(default)}
    for label, r in (("leave participants out", result), ("chosen on everyone", result["chosen_on_everyone"]),
                     ("defaults", result["defaults"])):
        print(f"{label:<24} test mean {r['mean_accuracy'] * 100:6.2f}%  min {r['min_accuracy'] * 100:6.2f}%", flush=True)
    return result


def sim_main(args: argparse.Namespace) -> int:
    pipelines = {"default": DEFAULTS, "seed000_std_svm_500_100": DEFAULTS.with_(**PEERS["seed000_std_svm_500_100"])}
    rows = []
    for name, s in pipelines.items():
        for subset, gestures in (("16", tuple(range(16))), ("6", SIX)):
            accs = [held_out_accuracy(gestures, s, seed=k)
                    for k in tqdm(range(args.seeds), desc=f"{name} {subset}", file=sys.stderr, leave=False)]
            rows.append({"pipeline": name, "gestures": subset, "accuracy": statistics.fmean(accs),
                         "per_seed": accs, "controller_delay_ms": s.delay_ms()})
            print(f"{name:<26} {subset:>2} gestures  held-out {rows[-1]['accuracy'] * 100:6.2f}%  "
                  f"(min of {args.seeds} seeds {min(accs) * 100:.2f}%)", flush=True)
    if args.json:
        write_json(args.json, rows)
    return 0


def train_main(args: argparse.Namespace) -> int:
    """The model of `dataset eval`'s split, written in the agent's safe format (model_store)."""
    try:
        train_reps = tuple(int(x) for x in args.train_reps.split(",") if x.strip())
        warnings: list[str] = []
        sessions = load_sessions(args.path, args.format, warnings)
        if args.session and args.session not in {x.id for x in sessions}:
            raise LoadError(f"{args.path}: no session {args.session!r} (found {', '.join(x.id for x in sessions)})")
        chosen = [x for x in sessions if x.id == args.session] if args.session else sessions
        fmt = "reps" if args.format == "reps" else "myo"
        parts, test, ids = [], [], []
        for sess, tr, te in splits(chosen, "within-session", DEFAULTS, fmt, train_reps):
            parts.extend(tr)
            test.extend(te)
            ids.append(sess.id)
        if not args.session:  # a model for use: all of the data
            parts, test = parts + test, []
        first = chosen[0]
        names = first.class_names
        if any(x.class_names != names or x.fs != first.fs or x.n_channels != first.n_channels for x in chosen):
            raise LoadError(f"{args.path}: sessions differ in classes, rate or channels; choose one with --session")
        model = train(parts, first.fs, first.n_channels, names, DEFAULTS, f"{'+'.join(ids)[:100]}-train")
    except (ValueError, LoadError) as e:
        print(f"sleevelink dataset train: {e}", file=sys.stderr)
        return 2
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    report = {"sessions": ids, "part": "training part" if args.session else "all", "dataset": str(args.path),
              "emg_levels": emg_levels(parts, first.fs, names)}  # the fuzzy grasp's calibration, as a sleeve's
    if test:
        correct, total = score(model, test)
        report.update(test_accuracy=correct / total if total else None, n_test_windows=total)
    model.report.update(report)
    out = args.out.with_suffix("")
    model_store.save(model, out)
    acc = report.get("test_accuracy")
    print(f"model {model.model_id}: {model.report['n_train_windows']} training windows of {', '.join(ids)} "
          f"({report['part']}), {first.n_channels} channels at {first.fs:g} Hz"
          + (f"; test part accuracy {acc * 100:.2f} %" if acc is not None else ""))
    print(f"written {out}.json and {out}.npz")
    return 0


ACTIONS = {"cv": cv_main, "sim": sim_main, "train": train_main}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.action in ACTIONS:
        return ACTIONS[args.action](args)
    try:
        s = defaults_for(args.protocol == "one-shot", args.adapt_reps is not None).with_(
            window_ms=args.window_ms, step_ms=args.step_ms, classifier=args.classifier, vote=args.vote,
            reject_threshold=args.reject_threshold, features=args.features)
        train_reps = tuple(int(x) for x in args.train_reps.split(",") if x.strip())
        if args.adapt_reps is not None and args.protocol != "cross-session":
            raise ValueError("--adapt-reps: only with --protocol cross-session")
    except ValueError as e:
        print(f"sleevelink dataset eval: {e}", file=sys.stderr)
        return 2
    adapt = (args.adapt_reps, args.adapt) if args.adapt_reps is not None else None
    warnings: list[str] = []
    try:
        sessions = load_sessions(args.path, args.format, warnings)
    except LoadError as e:
        print(f"sleevelink dataset eval: {e}", file=sys.stderr)
        return 2
    fmt = "reps" if args.format == "reps" else "myo"
    try:
        results = [run(sessions, args.protocol, s, fmt, train_reps,
                       "default" if argv_has_no_settings(args) else "chosen", warnings, adapt)]
        if args.peers:
            for name, kw in PEERS.items():
                results.append(run(sessions, args.protocol, s.with_(**kw), fmt, train_reps, name, warnings, adapt))
    except (LoadError, ValueError) as e:
        print(f"sleevelink dataset eval: {e}", file=sys.stderr)
        return 2
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    print_table(results)
    if args.json:
        out = dict(results[0])
        out["warnings"] = warnings
        out["peers"] = results[1:]
        write_json(args.json, out)
    return 0


def argv_has_no_settings(args: argparse.Namespace) -> bool:
    return all(getattr(args, k) is None for k in
               ("window_ms", "step_ms", "features", "classifier", "vote", "reject_threshold"))
