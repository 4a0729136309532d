"""`sleevelink dataset eval PATH`: offline accuracy on recorded sessions, beside the peer pipelines.

With no settings flags it evaluates exactly the live agent's defaults
(settings.DEFAULTS). ``--peers`` adds, on the same data and split, seed 000's
pipeline (per-channel std + RBF SVM at 200/50 and 500/100 ms) and LibEMG's
default (Hudgins time-domain features + LDA, 200 ms windows).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path
from typing import Any

from tqdm import tqdm

from .evaluation import PROTOCOLS, compute_ms_per_window, evaluate_split, splits
from .settings import DEFAULTS, Settings
from .sources.myo_readings import load_session, session_folders
from .sources.recording import LoadError, Session
from .sources.reps import load_reps

FORMATS = ("myo-readings", "reps")
PEERS = {
    "seed000_std_svm_200_50": dict(window_ms=200.0, step_ms=50.0, features=("std",), classifier="svm", vote=1),
    "seed000_std_svm_500_100": dict(window_ms=500.0, step_ms=100.0, features=("std",), classifier="svm", vote=1),
    "libemg_hudgins_lda_200": dict(window_ms=200.0, step_ms=50.0, features=("mav", "zc", "ssc", "wl"),
                                   classifier="lda", vote=1),
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sleevelink dataset", description="offline evaluation on recorded EMG datasets")
    sub = p.add_subparsers(dest="action", required=True)
    e = sub.add_parser("eval", help="evaluate a pipeline with the dataset's reference split")
    e.add_argument("path", type=Path, help="dataset folder")
    e.add_argument("--format", choices=FORMATS, default="myo-readings")
    e.add_argument("--protocol", choices=PROTOCOLS, default="within-session")
    e.add_argument("--train-reps", default="1,2,3", help="reps format: training repetitions, e.g. 1,2,3")
    e.add_argument("--window-ms", type=float)
    e.add_argument("--step-ms", type=float)
    e.add_argument("--features", help="a feature set name or comma-separated feature names")
    e.add_argument("--classifier", choices=("svm", "lda", "l1"))
    e.add_argument("--vote", type=int)
    e.add_argument("--reject-threshold", type=float)
    e.add_argument("--peers", action="store_true", help="also evaluate seed 000's and LibEMG's pipelines")
    e.add_argument("--json", type=Path, metavar="OUT", help="write the results as JSON")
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
        name: str) -> dict[str, Any]:
    rows, model = [], None
    todo = list(splits(sessions, protocol, s, fmt, train_reps))
    for sess, tr, te in tqdm(todo, desc=name, unit="session", file=sys.stderr):
        res, m = evaluate_split(sess, tr, te, s)
        model = model or (m, sess)
        rows.append({"id": res.id, "accuracy": res.accuracy, "n_test_windows": res.n_test_windows,
                     "n_train_windows": res.n_train_windows})
    accs = [r["accuracy"] for r in rows]
    m, sess = model
    compute = compute_ms_per_window(m, next(iter(sess.signals.values())))
    return {
        "name": name, "protocol": protocol, "sessions": rows,
        "mean_accuracy": statistics.fmean(accs), "median_accuracy": statistics.median(accs),
        "min_accuracy": min(accs), "window_ms": s.window_ms, "step_ms": s.step_ms, "vote": s.vote,
        "features": list(s.features), "classifier": s.classifier, "reject_threshold": s.reject_threshold,
        "compute_ms_per_window": compute, "controller_delay_ms": s.delay_ms(compute),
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


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        s = DEFAULTS.with_(window_ms=args.window_ms, step_ms=args.step_ms, classifier=args.classifier,
                           vote=args.vote, reject_threshold=args.reject_threshold,
                           features=args.features)
        train_reps = tuple(int(x) for x in args.train_reps.split(",") if x.strip())
    except ValueError as e:
        print(f"sleevelink dataset eval: {e}", file=sys.stderr)
        return 2
    warnings: list[str] = []
    try:
        sessions = load_sessions(args.path, args.format, warnings)
    except LoadError as e:
        print(f"sleevelink dataset eval: {e}", file=sys.stderr)
        return 2
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    fmt = "reps" if args.format == "reps" else "myo"
    results = [run(sessions, args.protocol, s, fmt, train_reps, "default" if argv_has_no_settings(args) else "chosen")]
    if args.peers:
        for name, kw in PEERS.items():
            results.append(run(sessions, args.protocol, s.with_(**kw), fmt, train_reps, name))
    print_table(results)
    if args.json:
        out = dict(results[0])
        out["warnings"] = warnings
        out["peers"] = results[1:]
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2))
    return 0


def argv_has_no_settings(args: argparse.Namespace) -> bool:
    return all(getattr(args, k) is None for k in
               ("window_ms", "step_ms", "features", "classifier", "vote", "reject_threshold"))
