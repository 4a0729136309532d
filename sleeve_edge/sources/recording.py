"""A recorded session as labelled segments: the shape every dataset loader returns."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


class LoadError(ValueError):
    """A dataset that cannot be used at all; the message names the path (and line)."""


@dataclass
class Segment:
    """One contiguous run of one label: rows start..stop of its source's signal."""

    source: str       # file it came from (a key of Session.signals)
    start: int
    stop: int
    label: int
    rep: int          # repetition number of this label within its file, from 1


@dataclass
class Session:
    id: str
    fs: float
    class_names: tuple[str, ...]
    format: str = ""  # the loader's format name: myo-readings or reps
    signals: dict[str, np.ndarray] = field(default_factory=dict)  # source -> (n_samples, n_channels)
    segments: list[Segment] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def n_channels(self) -> int:
        return next(iter(self.signals.values())).shape[1] if self.signals else 0

    def samples(self, seg: Segment) -> np.ndarray:
        return self.signals[seg.source][seg.start:seg.stop]

    def add(self, source: str, samples: np.ndarray, labels: np.ndarray, n_classes: int) -> None:
        """A file's signal and its labelled runs; runs with an unknown label are skipped with a warning."""
        if self.signals and samples.shape[1] != self.n_channels:
            self.warnings.append(f"{source}: {samples.shape[1]} channels, the session has {self.n_channels}; file skipped")
            return
        self.signals[source] = samples
        reps: dict[int, int] = {}
        for a, b, label in runs(labels):
            if not 0 <= label < n_classes:
                self.warnings.append(f"{source}: label {label} at row {a + 1} is not 0..{n_classes - 1}; run skipped")
                continue
            reps[label] = reps.get(label, 0) + 1
            self.segments.append(Segment(source, a, b, label, reps[label]))


def runs(labels: np.ndarray) -> list[tuple[int, int, int]]:
    """Contiguous runs of equal labels as (start, stop, label)."""
    if len(labels) == 0:
        return []
    edges = np.flatnonzero(np.diff(labels)) + 1
    starts = np.concatenate(([0], edges))
    stops = np.concatenate((edges, [len(labels)]))
    return [(int(a), int(b), int(labels[a])) for a, b in zip(starts, stops)]
