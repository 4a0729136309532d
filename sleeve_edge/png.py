"""The calibration's confusion matrix as a PNG picture (counts drawn in 3x5 digits)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from protocol.png import write_png

# 3x5 digits, for the counts in each cell
_DIGITS = {
    "0": "111101101101111", "1": "010110010010111", "2": "111001111100111", "3": "111001111001111",
    "4": "101101111001001", "5": "111100111001111", "6": "111100111101111", "7": "111001010010010",
    "8": "111101111101111", "9": "111101111001111",
}


def _text(img: np.ndarray, x: int, y: int, s: str, scale: int, color) -> None:
    for i, ch in enumerate(s):
        bits = _DIGITS.get(ch)
        if bits is None:
            continue
        for r in range(5):
            for c in range(3):
                if bits[r * 3 + c] == "1":
                    x0, y0 = x + (i * 4 + c) * scale, y + r * scale
                    img[y0:y0 + scale, x0:x0 + scale] = color


def confusion_png(path: Path, confusion: list[list[int]], cell: int = 28) -> None:
    """Rows are the truth, columns the decision; darker blue = more windows, each cell's count written in it."""
    m = np.asarray(confusion, dtype=np.float64)
    n = len(m)
    frac = m / np.maximum(m.sum(axis=1, keepdims=True), 1)
    img = np.full((n * cell, n * cell, 3), 255, np.uint8)
    for i in range(n):
        for j in range(n):
            v = frac[i, j]
            img[i * cell:(i + 1) * cell - 1, j * cell:(j + 1) * cell - 1] = (255 * (1 - v), 255 * (1 - 0.6 * v), 255)
            label = str(int(m[i, j]))
            scale = 1 if len(label) > 3 else 2
            color = (255, 255, 255) if v > 0.5 else (0, 0, 0)
            _text(img, j * cell + 2, i * cell + cell // 2 - 5, label, scale, color)
    write_png(path, img)
