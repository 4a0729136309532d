"""The calibration's confusion matrix as a figure: matplotlib (Agg), one cell per (truth, decision)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def confusion_figure(path: Path, confusion: list[list[int]], classes: list[str],
                     cv_accuracy: float | None = None) -> None:
    """Rows are the truth, columns the decision; colour is the row's share, each cell's count written in it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = np.asarray(confusion, dtype=np.float64)
    share = m / np.maximum(m.sum(axis=1, keepdims=True), 1)
    n = len(classes)
    fig, ax = plt.subplots(figsize=(1.2 + 0.55 * n, 1.0 + 0.5 * n), constrained_layout=True)
    im = ax.imshow(share, cmap="Blues", vmin=0.0, vmax=1.0)
    for i in range(n):
        for j in range(n):
            ax.text(j, i, str(int(m[i, j])), ha="center", va="center", fontsize=8,
                    color="white" if share[i, j] > 0.5 else "black")
    ax.set_xticks(range(n), classes, rotation=45, ha="right")
    ax.set_yticks(range(n), classes)
    ax.set_xlabel("decision")
    ax.set_ylabel("gesture performed")
    acc = "" if cv_accuracy is None else f": cross-validated accuracy {cv_accuracy:.1%}"
    ax.set_title(f"calibration confusion matrix (windows){acc}", fontsize=9)
    fig.colorbar(im, ax=ax, label="share of the row's windows")
    fig.savefig(path, dpi=120)
    plt.close(fig)
