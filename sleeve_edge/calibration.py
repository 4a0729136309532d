"""Calibration on the device: labelled recordings -> a trained model and a report.

The report holds the cross-validated accuracy (each class's recording cut
into contiguous folds, so overlapping windows never straddle train and test),
the confusion matrix, each class's rho range (seed 000 §IV-B) and the
training time.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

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
    settle = settle_samples(fs)
    parts = [(filter_offline(x, fs, s.filter)[settle:], label) for x, label in raw_parts]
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
    })
    return model


def report_text(report: dict[str, Any]) -> str:
    lines = [f"cross-validated accuracy: {report['cv_accuracy'] * 100:.1f} %" if report.get("cv_accuracy") is not None
             else "cross-validated accuracy: n/a (recordings too short)",
             f"training time: {report['training_s']:.2f} s", "rho range per class:"]
    for name, (lo, hi) in report["rho_range"].items():
        lines.append(f"  {name:<18} {lo:10.3f} .. {hi:10.3f}")
    names = report["classes"]
    lines.append("confusion matrix (rows truth, columns decided):")
    lines.append(" " * 18 + "".join(f"{n[:6]:>7}" for n in names))
    for n, row in zip(names, report["confusion"]):
        lines.append(f"  {n[:16]:<16}" + "".join(f"{v:>7}" for v in row))
    return "\n".join(lines)
