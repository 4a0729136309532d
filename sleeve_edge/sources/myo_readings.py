"""The myo-readings format: ``<root>/<session>/<label>.txt``, 8 channels + label per line.

See the dataset's README.md and SOURCE.md: about 200 Hz, signed 8-bit values,
labels 0..7; in files 1..7 the label alternates between 0 and the file's
gesture every 5 s. Ragged rows (a wrong number of columns) are reported with
file and line and skipped; the rest of the file is kept.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from protocol.vocabulary import load_vocabulary

from .recording import LoadError, Session

FS = 200.0
N_CHANNELS = 8


def read_file(path: Path, warnings: list[str]) -> np.ndarray:
    """(n, 9) int array of the file's good rows; each bad row adds a warning naming file:line."""
    try:
        text = path.read_text()
    except OSError as e:
        raise LoadError(f"{path}: cannot read ({e.strerror})") from None
    except UnicodeDecodeError:
        raise LoadError(f"{path}: not a text file") from None
    lines = text.splitlines()
    if not any(line.strip() for line in lines):
        raise LoadError(f"{path}: empty file")
    good = []
    for no, line in enumerate(lines, 1):
        if not line.strip():
            continue
        if line.count(",") != N_CHANNELS:
            warnings.append(f"{path}:{no}: {line.count(',') + 1} columns, expected {N_CHANNELS + 1}; row skipped")
            continue
        good.append(line)
    if not good:
        raise LoadError(f"{path}: no row has {N_CHANNELS + 1} columns")
    try:
        values = np.array(",".join(good).split(","), dtype=np.int16)
    except ValueError:
        return _parse_rows(path, good, warnings)
    return values.reshape(-1, N_CHANNELS + 1)


def _parse_rows(path: Path, lines: list[str], warnings: list[str]) -> np.ndarray:
    """Slow path when some row holds a non-integer: keep the rows that parse."""
    rows = []
    for no, line in enumerate(lines, 1):
        try:
            rows.append([int(x) for x in line.split(",")])
        except ValueError:
            warnings.append(f"{path}: row {no} of the well-formed rows is not integers; row skipped")
    if not rows:
        raise LoadError(f"{path}: no row of integers")
    return np.array(rows, dtype=np.int16)


def load_session(folder: Path) -> Session:
    """One session folder: every ``<label>.txt`` in it, cut into labelled segments."""
    vocab = load_vocabulary("myo8")
    files = sorted(folder.glob("*.txt"), key=lambda p: (len(p.stem), p.stem))
    files = [f for f in files if f.stem.isdigit()]
    if not files:
        raise LoadError(f"{folder}: no <label>.txt files (myo-readings format)")
    session = Session(folder.name, FS, vocab.names, format="myo-readings")
    for f in files:
        try:
            data = read_file(f, session.warnings)
        except LoadError as e:
            session.warnings.append(f"{e}; file skipped")
            continue
        session.add(str(f), data[:, :N_CHANNELS].astype(np.float32), data[:, N_CHANNELS], len(vocab))
    if not session.segments:
        raise LoadError(f"{folder}: no usable data ({'; '.join(session.warnings[:3])})")
    return session


def session_folders(root: Path) -> list[Path]:
    """The session folders under a dataset root (``_readings_*`` hand folders or the root itself)."""
    if not root.exists():
        raise LoadError(f"{root}: no such folder")
    if not root.is_dir():
        raise LoadError(f"{root}: not a folder")
    hands = sorted(p for p in root.iterdir() if p.is_dir() and p.name.startswith("_readings"))
    parents = hands or [root]
    found = [s for h in parents for s in sorted(h.iterdir()) if s.is_dir() and any(s.glob("[0-9]*.txt"))]
    if not found and any(root.glob("[0-9]*.txt")):
        found = [root]
    if not found:
        raise LoadError(f"{root}: no myo-readings session folders (expected <session>/<label>.txt)")
    return found
