"""`sleevelink dataset eval PATH --protocol stream`: wrong commands on a continuous real EMG stream.

Each session's test part (SOURCE.md's split: every gesture file from the onset of
repetition 5 to its end, with the rests and transitions between repetitions, in
recorded order) streams through the REAL sleeve core (sleeve_edge EdgeCore,
trained on the session's training part exactly as ``dataset eval`` trains) and the
REAL interpreter core (a command-set file, one robot, the forearm near level). Only
the composition root may hold both cores, so this lives here.

A motion command is *wrong* when it is neither what the label at its window's end
maps to (rest maps to no motion), nor, within ``--lag-ms`` after a label change,
what the previous label maps to (people lag the dataset's prompts). Per session and
in total:

- ``wrong_commands_per_min``; ``wrong_episodes_per_min`` (a run of the same wrong
  command over consecutive windows is one episode);
- ``onset_latency_ms`` p50 / p95: from a gesture label's onset to its first correct
  command (onsets with no correct command count in ``missed_onsets``);
- ``missed_fraction``: the share of gesture windows with no correct command in
  effect (a stored procedure or a goal is in effect from the window that sent it).

Every named *setting* (the old defaults, the new defaults, the sweep of ``--sweep``)
is scored on the same decisions in the same run.

Beside them, ``operator_lag_ms``: how long after a label's onset the operator's muscles
actually start (the EMG envelope crossing 30 % of the way from the part's rest level to its
gesture level). That lag is inside every onset latency above, whatever the settings.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
from tqdm import tqdm

from interpreter.config import DEFAULT_FILE, VJ_DIRECTIONS, CommandSet, ConfigError, InterpreterConfig, load_config
from interpreter.core import Interpreter
from interpreter.intent import IntentConfig
from protocol.messages import EmgBlock, GestureDecision, ImuSample
from runtime.json_file import json_out, write_json
from sleeve_edge.core import EdgeCore
from sleeve_edge.dataset_cli import load_folders
from sleeve_edge.evaluation import StreamPart, filtered, myo_split, myo_stream_parts
from sleeve_edge.settings import DEFAULTS, Settings
from sleeve_edge.sources.myo_readings import load_session, session_folders
from sleeve_edge.sources.recording import LoadError
from sleeve_edge.training import train

from .demo import percentiles

MYO8_FILE = DEFAULT_FILE.with_name("myo8.yaml")
MOTION = ("MM", "VJ", "SP", "PG", "FSM")
DISCRETE = ("SP", "PG")
BLOCK_SAMPLES = 5          # 25 ms blocks at 200 Hz, as a sleeve streams them
PART_GAP_NS = 2_000_000_000  # silence between two files' parts
DEFAULT_PITCH_DEG = -20.0  # forearm near level: above the -60 degree SP boundary, a PG ray meets the ground


@dataclass(frozen=True)
class Setting:
    """One point of the evaluation: the sleeve's settings and the interpreter's intent settings."""

    name: str
    sleeve: Settings
    intent: IntentConfig
    min_confidence: float = 0.0
    debounce_windows: int = 3
    rest_between_ms: float | None = None  # calibration: also train rest between repetitions (myo_split)

    def describe(self) -> dict[str, Any]:
        i = self.intent
        return {"name": self.name, "reject_threshold": self.sleeve.reject_threshold, "vote": self.sleeve.vote,
                "min_confidence": self.min_confidence, "class_min_confidence": dict(i.class_min_confidence),
                "onset": f"{i.onset_k} of {i.onset_n}", "hold_ms": i.hold_ms,
                "debounce_windows": self.debounce_windows, "onset_detect": self.sleeve.onset_detect,
                "rest_between_ms": self.rest_between_ms}


# The command-set file's settings before intent safety (issue 17): no gate, no confirmation.
OLD_DEFAULTS = Setting("old_defaults", DEFAULTS.with_(reject_threshold=0.0, vote=1), IntentConfig(), 0.0, 3)


# Calibration that also trains rest between repetitions, without 300 ms at each end (myo_split)
REST_BETWEEN_MS = 300.0


def file_setting(cfg: InterpreterConfig, sleeve: Settings = DEFAULTS) -> Setting:
    """What a command-set file ships (its safety gate and intent section) on the sleeve's defaults,
    calibrated with rest between repetitions."""
    return Setting("new_defaults", sleeve, cfg.intent, cfg.safety.min_confidence, cfg.safety.debounce_windows,
                   REST_BETWEEN_MS)


def command_identity(ctype: str, name: str, args: dict) -> tuple | None:
    """What a motion command does, comparable with what a rule maps to; None for no motion."""
    if ctype not in MOTION or name == "stop":
        return None
    if ctype == "VJ":
        which = "linear" if abs(args.get("linear", 0.0)) >= abs(args.get("angular", 0.0)) else "angular"
        sign = 1.0 if args.get(which, 0.0) >= 0 else -1.0
        return ("VJ", next(k for k, v in VJ_DIRECTIONS.items() if v == (which, sign)))
    if ctype == "MM" and "closure" in args:
        c = args["closure"]
        return ("MM", name, tuple(c) if isinstance(c, (list, tuple)) else (c,))
    return (ctype, name)


def rule_identity(cs: CommandSet, gesture: str, pitch: float, rest: str) -> tuple | None:
    if gesture == rest:
        return None
    m = cs.rule_for(gesture, pitch)
    if m is None:
        return None
    r = m[1]
    if r.ctype == "MM" and r.command != "ee":
        return ("MM", r.command, tuple(r.closure))
    return (r.ctype, r.command)


@dataclass
class Decisions:
    """The sleeve core's decisions over one session's stream, with the label at each window's end."""

    session: str
    parts: list[tuple[list[GestureDecision], np.ndarray]]  # per part: decisions, labels at their ends
    onsets: list[list[tuple[int, int]]]                     # per part: (t_ns, label before) of each change
    step_ms: float


def sleeve_decisions(session, s: Settings, rest_between_ms: float | None = None) -> Decisions:
    tr, _te = myo_split(session, filtered(session, s), one_shot=False, rest_between_ms=rest_between_ms)
    model = train(tr, session.fs, session.n_channels, session.class_names, s, model_id=session.id)
    parts, onsets = [], []
    t0 = 1_000_000_000
    ns_per_sample = 1e9 / session.fs
    for part in myo_stream_parts(session):
        core = EdgeCore(model, rest=session.class_names[0])
        out: list[GestureDecision] = []
        x = part.samples
        for a in range(0, len(x), BLOCK_SAMPLES):
            blk = x[a:a + BLOCK_SAMPLES]
            out += core.step(EmgBlock(t_ns=t0 + int(round(a * ns_per_sample)), fs=session.fs, samples=blk,
                                      label=int(part.labels[a])))
        idx = np.array([int(round((d.t_ns - t0) / ns_per_sample)) for d in out], dtype=np.int64)
        labels = part.labels[np.clip(idx, 0, len(x) - 1)]
        changes = np.flatnonzero(np.diff(part.labels)) + 1
        parts.append((out, labels))
        onsets.append([(t0 + int(round(c * ns_per_sample)), int(part.labels[c - 1])) for c in changes])
        t0 += int(round(len(x) * ns_per_sample)) + PART_GAP_NS
    return Decisions(session.id, parts, onsets, s.step_ms)


ENVELOPE_MS = 50.0      # RMS envelope of the operator-lag estimate
ACTIVE_SHARE = 0.3      # ... its threshold: this share of the way from rest level to gesture level
LAG_SPAN_S = (0.5, 1.5)  # ... looked for from this long before a label onset to this long after


def operator_lags_ms(parts: list[StreamPart], fs: float) -> list[float]:
    """Per gesture-label onset of the stream parts: ms from the label to the muscles' own onset
    (negative: the operator anticipated the prompt). Onsets whose envelope never crosses are left out."""
    w, before, after = int(ENVELOPE_MS * fs / 1000), int(LAG_SPAN_S[0] * fs), int(LAG_SPAN_S[1] * fs)
    out = []
    for part in parts:
        x, labels = part.samples.astype(np.float64), part.labels
        env = np.sqrt(np.convolve((x * x).mean(axis=1), np.ones(w) / w, mode="same"))
        if not (labels == 0).any() or not (labels != 0).any():
            continue
        rest, act = np.median(env[labels == 0]), np.median(env[labels != 0])
        threshold = rest + ACTIVE_SHARE * (act - rest)
        for c in np.flatnonzero(np.diff(labels)) + 1:
            if labels[c] == 0 or c < before:
                continue
            up = np.flatnonzero(env[c - before:c + after] > threshold)
            if len(up):
                out.append((up[0] - before) * 1000.0 / fs)
    return out


def interpreter_config(cfg: InterpreterConfig, st: Setting) -> InterpreterConfig:
    safety = msgspec.structs.replace(cfg.safety, min_confidence=st.min_confidence,
                                     debounce_windows=st.debounce_windows)
    return replace(cfg, intent=st.intent, safety=safety)


def interpret(cfg: InterpreterConfig, set_name: str, dec: Decisions, pitch: float) -> list[list[tuple | None]]:
    """Each decision's motion command (identity) for the set's robot, or None, per part."""
    core = Interpreter(replace(cfg, initial_set=set_name))
    robot = cfg.sets[set_name].robot
    out = []
    for decisions, _labels in dec.parts:
        issued = []
        for d in decisions:
            core.step(ImuSample(t_ns=d.t_ns, forearm=(0.0, pitch, 0.0), upper_arm=(0.0, pitch, 0.0)))
            ident = None
            for (kind, target), msg in core.step(d):
                if kind == "cmd" and target == robot:
                    ident = command_identity(msg.ctype, msg.name, msg.args) or ident
            issued.append(ident)
        out.append(issued)
    return out


def score(dec: Decisions, issued: list[list[tuple | None]], expected: dict[int, tuple | None],
          lag_ms: float) -> dict[str, Any]:
    wrong = episodes = windows = gesture_windows = served = 0
    latencies: list[float] = []
    missed_onsets = 0
    lag_ns = lag_ms * 1e6
    for (decisions, labels), cmds, onsets in zip(dec.parts, issued, dec.onsets):
        windows += len(decisions)
        prev_wrong: tuple | None = None
        changes = np.asarray([t for t, _ in onsets], dtype=np.int64)
        run_start, run_label, run_done, discrete_on = None, None, False, False
        for d, label, c in zip(decisions, labels, cmds):
            label = int(label)
            exp = expected.get(label)
            k = int(np.searchsorted(changes, d.t_ns, side="right"))  # label changes at or before t
            if label != run_label:
                if run_label not in (None, 0) and not run_done and run_start is not None:
                    missed_onsets += 1
                run_label, run_done, discrete_on = label, False, False
                run_start = int(changes[k - 1]) if k > 0 else None  # None: the run began before the stream
            correct = c is not None and c == exp
            lagging = False
            if c is not None and not correct and k > 0 and d.t_ns - changes[k - 1] <= lag_ns:
                lagging = c == expected.get(onsets[k - 1][1])
            is_wrong = c is not None and not correct and not lagging
            if is_wrong:
                wrong += 1
                episodes += c != prev_wrong
            prev_wrong = c if is_wrong else None
            if label != 0:
                gesture_windows += 1
                if correct and exp is not None and exp[0] in DISCRETE:
                    discrete_on = True
                served += correct or discrete_on
                if correct and not run_done:
                    run_done = True
                    if run_start is not None:
                        latencies.append((d.t_ns - run_start) / 1e6)
        if run_label not in (None, 0) and not run_done and run_start is not None:
            missed_onsets += 1
    minutes = windows * dec.step_ms / 60_000.0
    return {"minutes": minutes, "windows": windows, "wrong_commands": wrong, "wrong_episodes": episodes,
            "gesture_windows": gesture_windows, "served_windows": served, "latencies_ms": latencies,
            "missed_onsets": missed_onsets}


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per-session counts -> the reported figures (total pools every session)."""
    minutes = sum(r["minutes"] for r in rows)
    lat = [v for r in rows for v in r["latencies_ms"]]
    p = percentiles(lat)
    gw = sum(r["gesture_windows"] for r in rows)
    return {
        "minutes": round(minutes, 3),
        "wrong_commands_per_min": round(sum(r["wrong_commands"] for r in rows) / minutes, 3) if minutes else None,
        "wrong_episodes_per_min": round(sum(r["wrong_episodes"] for r in rows) / minutes, 3) if minutes else None,
        "onset_latency_ms": {"p50": p["p50"], "p95": p["p95"], "n": p["n"]},
        "missed_onsets": sum(r["missed_onsets"] for r in rows),
        "missed_fraction": round(1.0 - sum(r["served_windows"] for r in rows) / gw, 4) if gw else None,
    }


def evaluate(sessions, cfg: InterpreterConfig, set_name: str, settings: list[Setting], pitch: float,
             lag_ms: float, warnings: list[str], progress: bool = True) -> list[dict[str, Any]]:
    """Every setting scored on every session; the sleeve core runs once per distinct sleeve setting."""
    cs = cfg.sets[set_name]
    if cs.fsm is not None or cs.grasp is not None:
        raise ConfigError(f"{cfg.path}: set {set_name}: the stream evaluation scores rule sets only")
    rest = cfg.vocabulary.rest
    per: dict[str, list[dict[str, Any]]] = {st.name: [] for st in settings}
    for sess in tqdm(sessions, desc="stream", unit="session", file=sys.stderr, disable=not progress):
        names = sess.class_names
        if tuple(names) != tuple(cfg.vocabulary.names):
            raise ConfigError(f"{cfg.path}: vocabulary {cfg.vocabulary.name} is not the dataset's "
                              f"({', '.join(names)})")
        expected = {i: rule_identity(cs, n, pitch, rest) for i, n in enumerate(names)}
        cache: dict[tuple, Decisions] = {}
        for st in settings:
            key = (st.sleeve, st.rest_between_ms)
            try:
                if key not in cache:
                    cache[key] = sleeve_decisions(sess, st.sleeve, st.rest_between_ms)
                dec = cache[key]
            except ValueError as e:
                warnings.append(f"session {sess.id} not evaluated ({st.name}): {e}")
                continue
            row = score(dec, interpret(interpreter_config(cfg, st), set_name, dec, pitch), expected, lag_ms)
            per[st.name].append({"id": sess.id, **row})
    results = []
    for st in settings:
        rows = per[st.name]
        if not rows:
            raise LoadError(f"no session could be evaluated ({'; '.join(warnings[-3:])})")
        results.append({**st.describe(), "total": summarise(rows),
                        "sessions": [{"id": r["id"], **summarise([r])} for r in rows]})
    return results


CONFIDENCE_GATES = (0.0, 0.6, 0.7, 0.75, 0.8, 0.85)  # min_confidence on the SVM's closest call: m = 0.2 .. 0.87
ONSETS = ((1, 1), (2, 3), (3, 4), (4, 5), (6, 8))


def sweep(new: Setting) -> list[Setting]:
    """The settings the defaults were chosen from: each idea alone and together, on both calibrations.

    The confidence gate (min_confidence on the SVM's closest call: LibEMG's rejection), onset
    confirmation (k of n), the force gate (min_force) with the hold-last latch, and the
    calibration that also trains rest between repetitions (rest_between_ms).
    """
    out = []
    for calib, rb in (("cal_rest_between", new.rest_between_ms), ("cal_rest_file", None)):
        for gate in CONFIDENCE_GATES:
            for k, n in ONSETS:
                for force, hold in ((0.0, 0.0), (0.05, 75.0)):
                    if rb is None and (k, n) not in ((1, 1), (4, 5)):
                        continue
                    out.append(Setting(f"{calib}_conf{gate:g}_k{k}of{n}_force{force:g}_hold{hold:g}", new.sleeve,
                                       IntentConfig(min_force=force, onset_k=k, onset_n=n, hold_ms=hold),
                                       gate, new.debounce_windows, rb))
    return out


def plot(results: list[dict[str, Any]], chosen: str, path: Path, lag_p50: float | None, title_extra: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5))
    seen: set[bool] = set()
    for r in results:
        t = r["total"]
        x, y = t["onset_latency_ms"]["p50"], t["wrong_episodes_per_min"]
        if x is None:
            continue
        if r["name"] == chosen:
            ax.scatter([x], [y], s=160, marker="*", color="C3", zorder=3, label=f"chosen: {r['name']}")
        elif r["name"] == OLD_DEFAULTS.name:
            ax.scatter([x], [y], s=90, marker="s", color="k", zorder=3, label="old defaults")
        else:
            between = r["rest_between_ms"] is not None
            ax.scatter([x], [y], s=18, color="C0" if between else "C7", alpha=0.7,
                       label=("sweep, rest trained between repetitions" if between else
                              "sweep, rest from the rest file only") if between not in seen else None)
            seen.add(between)
    ax.axhline(2.0, color="C2", ls="--", lw=1, label="goal: 2 wrong episodes/min")
    ax.axvline(250.0, color="C1", ls="--", lw=1, label="goal: onset p50 250 ms")
    if lag_p50 is not None:
        ax.axvline(lag_p50, color="0.4", ls=":", lw=1.2, label=f"operator's own lag p50 ({lag_p50:.0f} ms, from the EMG)")
    ax.set_yscale("symlog", linthresh=1.0)
    top = max((r["total"]["wrong_episodes_per_min"] or 0.0) for r in results)
    ax.set_ylim(0.0, max(top, 2.0) * 1.5)
    ax.set_xlabel("onset latency p50 (ms, label onset to first correct command)")
    ax.set_ylabel("wrong episodes per minute")
    best = next(r for r in results if r["name"] == chosen)["total"]
    ax.set_title(f"Stream evaluation, myo-readings: chosen {best['wrong_episodes_per_min']:.2f} wrong episodes/min "
                 f"at {best['onset_latency_ms']['p50']:.0f} ms p50\n{title_extra}", fontsize=9)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sleevelink dataset eval --protocol stream",
                                description="wrong commands, onset latency and misses on a continuous EMG stream")
    p.add_argument("path", type=Path, help="myo-readings dataset folder")
    p.add_argument("--protocol", choices=("stream",), default="stream")
    p.add_argument("--format", choices=("myo-readings",), default="myo-readings")
    p.add_argument("--command-set", type=Path, default=MYO8_FILE, metavar="FILE",
                   help=f"command-set file (default {MYO8_FILE.name})")
    p.add_argument("--robot", help="robot id whose command set to drive (default: the file's initial set's robot)")
    p.add_argument("--lag-ms", type=float, default=500.0, help="allowance for lagging a label change (default 500)")
    p.add_argument("--pitch-deg", type=float, default=DEFAULT_PITCH_DEG,
                   help=f"forearm pitch held through the stream (default {DEFAULT_PITCH_DEG:g})")
    p.add_argument("--sessions", type=int, metavar="N", help="only N sessions, spread over the participants")
    p.add_argument("--sweep", action="store_true", help="also score the settings the defaults were chosen from")
    p.add_argument("--png", type=Path, metavar="FILE", help="trade-off curve (with --sweep)")
    p.add_argument("--json", type=json_out, metavar="OUT", help="write the results as JSON")
    return p


def load_sessions(path: Path, n: int | None, warnings: list[str]) -> list:
    """Every session, or n of them spread evenly over the sorted folders (so over the participants)."""
    folders = session_folders(path)
    if n is not None and 0 < n < len(folders):
        folders = [folders[int(round(i))] for i in np.linspace(0, len(folders) - 1, n)]
    return load_folders(path, folders, load_session, warnings)


def set_for(cfg: InterpreterConfig, robot: str | None) -> str:
    if robot is None:
        return cfg.initial_set
    if robot not in cfg.robots:
        raise ConfigError(f"{cfg.path}: --robot {robot!r}: no such robot ({', '.join(cfg.robots)})")
    if cfg.sets[cfg.initial_set].robot == robot:
        return cfg.initial_set
    return next(n for n, s in cfg.sets.items() if s.robot == robot)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    prog = "sleevelink dataset eval"
    if args.lag_ms < 0 or not math.isfinite(args.lag_ms):
        print(f"{prog}: --lag-ms {args.lag_ms}: must be >= 0", file=sys.stderr)
        return 2
    warnings: list[str] = []
    try:
        cfg = load_config(args.command_set)
        set_name = set_for(cfg, args.robot)
        sessions = load_sessions(args.path, args.sessions, warnings)
        new = file_setting(cfg)
        settings = [OLD_DEFAULTS, new] + (sweep(new) if args.sweep else [])
        results = evaluate(sessions, cfg, set_name, settings, args.pitch_deg, args.lag_ms, warnings)
        lag = percentiles([v for sess in sessions for v in operator_lags_ms(myo_stream_parts(sess), sess.fs)], digits=1)
    except (ConfigError, LoadError) as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return 2
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    width = max(len(r["name"]) for r in results) + 2
    print(f"{'setting':<{width}}{'wrong/min':>11}{'episodes/min':>14}{'onset p50':>11}{'p95':>8}{'missed':>8}")
    for r in results:
        t = r["total"]
        print(f"{r['name']:<{width}}{t['wrong_commands_per_min']:>11.2f}{t['wrong_episodes_per_min']:>14.2f}"
              f"{_ms(t['onset_latency_ms']['p50']):>11}{_ms(t['onset_latency_ms']['p95']):>8}"
              f"{t['missed_fraction'] * 100:>7.1f}%")
    print(f"the operator's own lag, label onset to muscle onset: p50 {_ms(lag['p50'])} ms, p95 {_ms(lag['p95'])} ms "
          f"({lag['n']} onsets): inside every onset latency above")
    if args.png:
        plot(results, new.name, args.png, lag["p50"], f"{len(sessions)} sessions, set {set_name}, lag allowance "
             f"{args.lag_ms:g} ms, forearm pitch {args.pitch_deg:g} deg")
    if args.json:
        out = {"protocol": "stream", "command_set": str(args.command_set), "set": set_name,
               "robot": cfg.sets[set_name].robot, "lag_ms": args.lag_ms, "pitch_deg": args.pitch_deg,
               "sessions": len(sessions), "old_defaults": results[0], "new_defaults": results[1],
               "operator_lag_ms": lag, "sweep": results[2:], "warnings": warnings}
        write_json(args.json, out)
    return 0


def _ms(v) -> str:
    return "-" if v is None else f"{v:.0f}"
