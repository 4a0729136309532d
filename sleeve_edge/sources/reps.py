"""LibEMG's repetition format: a folder of ``R_<rep>_C_<class>.csv`` (samples x channels).

An optional ``meta.json`` gives ``fs`` (default 1000 Hz) and ``class_names``
(default ``class_<c>``). Each file is one segment of class <c>, repetition <rep>.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from .recording import LoadError, Session

NAME_RE = re.compile(r"^R_(\d+)_C_(\d+)\.csv$")


def _read_csv(path: Path, warnings: list[str]) -> np.ndarray | None:
    rows, width = [], None
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        warnings.append(f"{path}: cannot read ({e}); file skipped")
        return None
    for no, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            vals = [float(v) for v in line.split(",")]
        except ValueError:
            if no == 1:  # a header row
                continue
            warnings.append(f"{path}:{no}: not numbers; row skipped")
            continue
        if width is None:
            width = len(vals)
        if len(vals) != width:
            warnings.append(f"{path}:{no}: {len(vals)} columns, expected {width}; row skipped")
            continue
        rows.append(vals)
    if not rows:
        warnings.append(f"{path}: empty file; file skipped")
        return None
    return np.array(rows, dtype=np.float32)


def load_reps(folder: Path) -> Session:
    folder = Path(folder)
    if not folder.is_dir():
        raise LoadError(f"{folder}: no such folder")
    meta = {}
    meta_path = folder / "meta.json"
    if meta_path.exists():
        try:
            meta = json.loads(meta_path.read_text())
        except json.JSONDecodeError as e:
            raise LoadError(f"{meta_path}:{e.lineno}: not JSON ({e.msg})") from None
    files = []
    for p in sorted(folder.glob("*.csv")):
        m = NAME_RE.match(p.name)
        if m:
            files.append((int(m.group(1)), int(m.group(2)), p))
    if not files:
        raise LoadError(f"{folder}: no R_<rep>_C_<class>.csv files (LibEMG reps format)")
    n_classes = max(c for _, c, _ in files) + 1
    names = meta.get("class_names") or [f"class_{c}" for c in range(n_classes)]
    if len(names) < n_classes:
        raise LoadError(f"{meta_path}: class_names has {len(names)} names, files use {n_classes} classes")
    session = Session(folder.name, float(meta.get("fs", 1000.0)), tuple(names), format="reps")
    for rep, c, p in sorted(files):
        data = _read_csv(p, session.warnings)
        if data is not None:
            before = len(session.segments)
            session.add(str(p), data, np.full(len(data), c), n_classes)
            for seg in session.segments[before:]:
                seg.rep = rep
    if not session.segments:
        raise LoadError(f"{folder}: no usable data ({'; '.join(session.warnings[:3])})")
    return session
