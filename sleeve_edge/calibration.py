"""Calibration on the device: labelled recordings -> a trained model and a report.

The report holds the cross-validated accuracy (each class's recording cut
into contiguous folds, so overlapping windows never straddle train and test),
the confusion matrix, each class's rho range (seed 000 §IV-B) and the
training time.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from protocol.emg_levels import levels, window_samples

from .adaptation import METHODS, adapt
from .evaluation import score_predictions
from .filters import filter_offline, settle_samples
from .model_store import EdgeModel
from .settings import Settings
from .training import Part, train

N_FOLDS = 4


def calibrate(raw_parts: list[Part], fs: float, class_names: tuple[str, ...], s: Settings,
              model_id: str = "") -> EdgeModel:
    """Filter each recording, cross-validate, train on all of it; the report goes in model.report."""
    t0 = time.perf_counter()
    parts = _prepared(raw_parts, fs, s)
    n_ch = parts[0][0].shape[1]
    labels = sorted({label for _, label in parts})
    confusion = np.zeros((len(class_names), len(class_names)), dtype=np.int64)
    for k in range(N_FOLDS):
        tr, te = [], []
        for x, label in parts:
            chunks = np.array_split(x, N_FOLDS)
            te.append((chunks[k], label))
            tr.extend((c, label) for i, c in enumerate(chunks) if i != k)
        try:
            fold = train(tr, fs, n_ch, class_names, s)
        except ValueError:
            continue  # recordings too short for folds; the model below still trains on all
        for truth, pred in score_predictions(fold, te):
            np.add.at(confusion, (truth, pred), 1)
    model = train(parts, fs, n_ch, class_names, s, model_id)
    total = confusion.sum()
    model.report.update({
        "cv_accuracy": float(np.trace(confusion) / total) if total else None,
        "confusion": confusion[np.ix_(labels, labels)].tolist(),
        "classes": [class_names[i] for i in labels],
        "rho_range": {class_names[int(c)]: [float(lo), float(hi)]
                      for c, lo, hi in zip(model.force.classes, model.force.rho_min, model.force.rho_max)},
        "training_s": time.perf_counter() - t0,
        "seconds_per_class": {class_names[label]: len(x) / fs for x, label in parts},
        "emg_levels": emg_levels(parts, fs, class_names),
    })
    return model


def emg_levels(parts: list[Part], fs: float, class_names: tuple[str, ...]) -> dict[str, list[float]]:
    """Gesture -> each channel's median MAV2 in its filtered recordings (protocol.emg_levels):
    what the interpreter's grasp takes its flexor and extensor channels and ranges from."""
    by_class: dict[int, list[np.ndarray]] = {}
    for x, label in parts:
        by_class.setdefault(label, []).append(x)
    return {class_names[label]: levels(xs, fs) for label, xs in sorted(by_class.items())
            if any(len(x) >= window_samples(fs) for x in xs)}


def _prepared(raw_parts: list[Part], fs: float, s: Settings) -> list[Part]:
    settle = settle_samples(fs)
    return [(filter_offline(x, fs, s.filter)[settle:], label) for x, label in raw_parts]


def calibrate_adapted(raw_new: list[Part], earlier_raw: list[list[Part]], fs: float, class_names: tuple[str, ...],
                      s: Settings, model_id: str = "", method: str = METHODS[0]) -> EdgeModel:
    """A returning user: the earlier calibrations' recordings and the new ones (adaptation.py).

    With one short recording a gesture there is nothing to hold out: the confusion is that of
    the new recordings themselves, and the report says so.
    """
    t0 = time.perf_counter()
    new = _prepared(raw_new, fs, s)
    model = adapt([_prepared(e, fs, s) for e in earlier_raw], new, fs, new[0][0].shape[1], class_names, s,
                  method, model_id)
    labels = sorted({label for _, label in new})
    confusion = np.zeros((len(class_names), len(class_names)), dtype=np.int64)
    for truth, pred in score_predictions(model, new):
        np.add.at(confusion, (truth, pred), 1)
    model.report.update({
        "cv_accuracy": None, "accuracy_on_new_recordings": float(np.trace(confusion) / max(confusion.sum(), 1)),
        "earlier_sessions": len(earlier_raw), "confusion": confusion[np.ix_(labels, labels)].tolist(),
        "classes": [class_names[i] for i in labels],
        "rho_range": {class_names[int(c)]: [float(lo), float(hi)]
                      for c, lo, hi in zip(model.force.classes, model.force.rho_min, model.force.rho_max)},
        "training_s": time.perf_counter() - t0,
        "seconds_per_class": {class_names[label]: len(x) / fs for x, label in raw_new},
        "emg_levels": emg_levels(new, fs, class_names),  # the new electrode positions' own
    })
    return model


def save_recordings(folder: Path, name: str, raw_parts: list[Part], fs: float, class_names: tuple[str, ...]) -> None:
    """One calibration's raw recordings, kept beside the model so a later calibration can adapt from them."""
    folder.mkdir(parents=True, exist_ok=True)
    arrays = {f"x{i}": x for i, (x, _) in enumerate(raw_parts)}
    arrays.update(labels=np.array([label for _, label in raw_parts]), fs=np.array(fs),
                  class_names=np.array(class_names))
    np.savez(folder / f"{name}.npz", **arrays)


def load_recordings(folder: Path, fs: float, n_channels: int, class_names: tuple[str, ...]) -> list[list[Part]]:
    """Every earlier calibration in folder made at this rate, channel count and vocabulary."""
    out = []
    for f in sorted(folder.glob("*.npz")):
        with np.load(f, allow_pickle=False) as z:
            if (float(z["fs"]) != fs or tuple(z["class_names"].tolist()) != tuple(class_names)
                    or z["x0"].shape[1] != n_channels):
                continue
            out.append([(z[f"x{i}"], int(label)) for i, label in enumerate(z["labels"])])
    return out


def report_text(report: dict[str, Any]) -> str:
    if report.get("adaptation"):
        head = (f"adapted ({report['adaptation']}) from {report['earlier_sessions']} earlier calibration(s); "
                f"accuracy on the new recordings themselves: {report['accuracy_on_new_recordings'] * 100:.1f} %")
    elif report.get("cv_accuracy") is not None:
        head = f"cross-validated accuracy: {report['cv_accuracy'] * 100:.1f} %"
    else:
        head = "cross-validated accuracy: n/a (recordings too short)"
    lines = [head,
             f"training time: {report['training_s']:.2f} s", "rho range per class:"]
    for name, (lo, hi) in report["rho_range"].items():
        lines.append(f"  {name:<18} {lo:10.3f} .. {hi:10.3f}")
    names = report["classes"]
    lines.append("confusion matrix (rows truth, columns decided):")
    lines.append(" " * 18 + "".join(f"{n[:6]:>7}" for n in names))
    for n, row in zip(names, report["confusion"]):
        lines.append(f"  {n[:16]:<16}" + "".join(f"{v:>7}" for v in row))
    return "\n".join(lines)
