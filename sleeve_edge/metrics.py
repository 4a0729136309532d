"""The field's offline metrics of a classifier's decisions (as LibEMG's offline_metrics defines them).

Over N decisions with truth y_i, decision yhat_i and rejection flags r_i:

- CA (accuracy): (1/N) sum [yhat_i == y_i], a rejected decision counting as rest;
- AER (active error rate): (1/N) sum [yhat_i != y_i and yhat_i != rest]: the wrong
  decisions that would move something;
- INS (instability): (1/N) sum_{i>=2} [yhat_i != yhat_{i-1}], counted along each
  test part (a part's first decision has no predecessor);
- REJ_RATE (rejection rate): (1/N) sum r_i;
- F1 per class: 2 P R / (P + R), with precision P = TP / (TP + FP) and recall
  R = TP / (TP + FN) of that class.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np


def offline_metrics(parts: Iterable[tuple[np.ndarray, np.ndarray, np.ndarray]], class_names: tuple[str, ...],
                    rest: int = 0) -> dict[str, Any]:
    """parts: (truth, decided, rejected) arrays of each test part, in time order."""
    truth, pred, rej, changes = [], [], [], 0
    for t, p, r in parts:
        truth.append(np.asarray(t))
        pred.append(np.asarray(p))
        rej.append(np.asarray(r, dtype=bool))
        changes += int((np.diff(p) != 0).sum()) if len(p) > 1 else 0
    if not truth:
        raise ValueError("no decisions to score")
    y, yhat, r = np.concatenate(truth), np.concatenate(pred), np.concatenate(rej)
    n = len(y)
    f1 = {}
    for c in sorted(set(y.tolist()) | set(yhat.tolist())):
        tp = int(((yhat == c) & (y == c)).sum())
        fp = int(((yhat == c) & (y != c)).sum())
        fn = int(((yhat != c) & (y == c)).sum())
        prec = tp / (tp + fp) if tp + fp else 0.0
        rec = tp / (tp + fn) if tp + fn else 0.0
        f1[class_names[c]] = 2 * prec * rec / (prec + rec) if prec + rec else 0.0
    return {
        "accuracy": float((yhat == y).mean()),
        "active_error_rate": float(((yhat != y) & (yhat != rest)).sum() / n),
        "instability": changes / n,
        "rejection_rate": float(r.mean()),
        "f1_per_class": f1,
        "n_decisions": n,
    }
