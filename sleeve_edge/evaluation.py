"""Offline evaluation on recorded sessions with the dataset's reference split.

myo-readings (its SOURCE.md): per session, gesture repetitions 1-4 train and 5
on test; the rest file 0.txt: first two thirds train, last third test. The
rest runs between repetitions in files 1..7 are not used. One-shot:
repetition 1 of each gesture and the first 2 s of 0.txt train; same test part.
Cross-session: each session is tested (same test part) by a model trained on
the training parts of the participant's other sessions; with K adaptation
repetitions (a returning user, adaptation.py) the model also sees the new
session's first K repetitions of each gesture and the first K/4 of its rest
file's training part (the same share of rest as the four training
repetitions have), and is tested on the same test part.

reps (LibEMG): repetitions in --train-reps train, the others test; one-shot
trains on the first 2 s of the first training repetition of each class.

Accuracy is per window: a rejected decision counts as rest; the vote runs
along each test part in time order.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .adaptation import CLASS_SHIFT, adapt
from .features import extract
from .filters import StreamingFilter, filter_offline
from .metrics import offline_metrics
from .model_store import EdgeModel
from .postprocess import vote_sequence
from .settings import Settings
from .sources.recording import Session
from .training import Part, train, window_features
from .windows import to_samples

PROTOCOLS = ("within-session", "one-shot", "cross-session")
ONE_SHOT_S = 2.0


def filtered(session: Session, s: Settings) -> dict[str, np.ndarray]:
    """Each file filtered as one stream, as the live filter would see it."""
    return {src: filter_offline(x, session.fs, s.filter) for src, x in session.signals.items()}


def _is_rest_file(source: str) -> bool:
    return source.replace("\\", "/").rsplit("/", 1)[-1] == "0.txt"


def rest_file_training(n: int, reps: int) -> tuple[int, int]:
    """The rest file of n samples: (the end of the share its first ``reps`` of the four training
    repetitions get, the end of its training part, the first two thirds)."""
    cut = int(round(n * 2 / 3))
    return int(round(cut * reps / 4)), cut


def myo_split(session: Session, sig: dict[str, np.ndarray], one_shot: bool,
              rest_between_ms: float | None = None, reps: int = 4) -> tuple[list[Part], list[Part]]:
    """SOURCE.md's split. ``rest_between_ms`` (the stream calibration): also train rest on the
    rests between the training repetitions of files 1..7, each without its first and last
    ``rest_between_ms`` (the operator still releasing the last gesture, or already starting
    the next one: people lag and lead the prompts). ``reps`` < 4 (a returning user's few
    repetitions): train on gesture repetitions 1..reps and that share of the rest file's
    training part."""
    train_parts, test_parts = [], []
    for seg in session.segments:
        x = sig[seg.source][seg.start:seg.stop]
        if rest_between_ms is not None and seg.label == 0 and not _is_rest_file(seg.source):
            if 1 < seg.rep <= 5:  # rest rep r precedes gesture rep r: 2..5 follow a training repetition
                trim = int(rest_between_ms * session.fs / 1000)
                train_parts.append((x[trim:len(x) - trim], 0))
            continue
        if _is_rest_file(seg.source):
            head_n, cut = rest_file_training(len(x), min(reps, 4))
            head = x[:int(ONE_SHOT_S * session.fs)] if one_shot else x[:head_n]
            train_parts.append((head, seg.label))
            test_parts.append((x[cut:], seg.label))
        elif seg.label != 0:
            if seg.rep <= (1 if one_shot else min(reps, 4)):
                train_parts.append((x, seg.label))
            elif seg.rep >= 5:  # one-shot leaves repetitions 2-4 unused: the test part is the same
                test_parts.append((x, seg.label))
    return train_parts, test_parts


def reps_split(session: Session, sig: dict[str, np.ndarray], one_shot: bool,
               train_reps: tuple[int, ...]) -> tuple[list[Part], list[Part]]:
    train_parts, test_parts, first = [], [], {}
    for seg in session.segments:
        x = sig[seg.source][seg.start:seg.stop]
        if seg.rep in train_reps:
            if one_shot:
                if first.setdefault(seg.label, seg.rep) == seg.rep:
                    train_parts.append((x[:int(ONE_SHOT_S * session.fs)], seg.label))
            else:
                train_parts.append((x, seg.label))
        else:
            test_parts.append((x, seg.label))
    return train_parts, test_parts


@dataclass
class SessionResult:
    id: str
    accuracy: float
    n_test_windows: int
    n_train_windows: int
    metrics: dict | None = None  # metrics.offline_metrics of the test part


def decisions(model: EdgeModel, test_parts: list[Part], rest: int = 0):
    """(truth, decided, rejected) arrays of every test part's windows, after rejection and vote."""
    s = model.settings
    for x, label in test_parts:
        f = window_features(x, model.fs, s)
        if not len(f):
            continue
        pred, conf = model.classifier.predict(f)
        rejected = conf < s.reject_threshold
        yield np.full(len(f), label), vote_sequence(np.where(rejected, rest, pred), s.vote), rejected


def score_predictions(model: EdgeModel, test_parts: list[Part], rest: int = 0):
    """(truth, decided) label arrays of every test part's windows, after rejection and vote."""
    for truth, pred, _rejected in decisions(model, test_parts, rest):
        yield truth, pred


def score(model: EdgeModel, test_parts: list[Part], rest: int = 0) -> tuple[int, int]:
    """(correct, total) windows over the test parts."""
    correct = total = 0
    for truth, pred in score_predictions(model, test_parts, rest):
        correct += int((pred == truth).sum())
        total += len(pred)
    return correct, total


def evaluate_split(session: Session, train_parts: list[Part], test_parts: list[Part],
                   s: Settings) -> tuple[SessionResult, EdgeModel]:
    model = train(train_parts, session.fs, session.n_channels, session.class_names, s)
    scored = list(decisions(model, test_parts))
    m = offline_metrics(scored, session.class_names) if scored else None
    total = m["n_decisions"] if m else 0
    acc = m["accuracy"] if m else float("nan")
    return SessionResult(session.id, acc, total, model.report["n_train_windows"], m), model


def evaluate_adapted(session: Session, earlier: list[list[Part]], new: list[Part], test_parts: list[Part],
                     s: Settings, method: str, lam: float = CLASS_SHIFT) -> tuple[SessionResult, EdgeModel]:
    model = adapt(earlier, new, session.fs, session.n_channels, session.class_names, s, method, lam=lam)
    scored = list(decisions(model, test_parts))
    m = offline_metrics(scored, session.class_names) if scored else None
    return SessionResult(session.id, m["accuracy"] if m else float("nan"), m["n_decisions"] if m else 0,
                         model.report["n_train_windows"], m), model


def returning_split(session: Session, sig: dict[str, np.ndarray], k: int,
                    first: int = 1) -> tuple[list[Part], list[Part]]:
    """Inside the training part alone: (gesture repetitions first..first+k-1 and the same k quarters
    of the rest file's training part, as a returning user's new repetitions; the other training
    repetitions 1..4 and the rest of that training part, held out). Choosing an adaptation this
    way never sees a test part. ``first`` > 1 rotates which repetitions are the new ones
    (``dataset cv --adapt-folds``)."""
    if not (1 <= first and first + k - 1 <= 4):
        raise ValueError(f"repetitions {first}..{first + k - 1}: the training repetitions are 1..4")
    new, held = [], []
    for seg in session.segments:
        x = sig[seg.source][seg.start:seg.stop]
        if _is_rest_file(seg.source):
            a, cut = rest_file_training(len(x), first - 1)
            b = rest_file_training(len(x), first - 1 + k)[0]
            new.append((x[a:b], seg.label))
            held.extend((piece, seg.label) for piece in (x[:a], x[b:cut]) if len(piece))
        elif seg.label != 0 and seg.rep <= 4:
            (new if first <= seg.rep < first + k else held).append((x, seg.label))
    return new, held


def adapt_splits(sessions: list[Session], s: Settings, fmt: str, k: int, inner: bool = False, fold: int = 1):
    """(session, earlier sessions' training parts, the new session's first k repetitions, its test
    part); ``inner``: the new repetitions and the held-out part both from its training part
    (returning_split, its repetitions fold..fold+k-1 the new ones), for choosing an adaptation."""
    if fmt == "reps":
        raise ValueError("--adapt-reps: the myo-readings format only (its repetitions are numbered per file)")
    top = 3 if inner else 4  # inner: at least one training repetition is left to hold out
    if not 1 <= k <= top:
        raise ValueError(f"--adapt-reps {k}: 1 to {top} (the training repetitions of the reference split"
                         + (", one held out)" if inner else ")"))
    if inner and not 1 <= fold <= 5 - k:
        raise ValueError(f"--adapt-folds: fold {fold} with --adapt-reps {k}: folds 1 to {5 - k} (each fold's new "
                         f"repetitions among the training repetitions 1..4)")
    sig = {sess.id: filtered(sess, s) for sess in sessions}
    for sess in sessions:
        others = [o for o in sessions if o.id != sess.id and participant(o.id) == participant(sess.id)]
        if not others:
            continue
        earlier = [myo_split(o, sig[o.id], False)[0] for o in others]
        if inner:
            yield sess, earlier, *returning_split(sess, sig[sess.id], k, fold)
        else:
            yield sess, earlier, myo_split(sess, sig[sess.id], False, reps=k)[0], myo_split(sess, sig[sess.id], False)[1]


def participant(session_id: str) -> str:
    return session_id.split("-")[0]


def splits(sessions: list[Session], protocol: str, s: Settings, fmt: str,
           train_reps: tuple[int, ...] = ()):
    """(session, train parts, test parts) for every session under the protocol."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol {protocol!r}: choose from {', '.join(PROTOCOLS)}")

    def cut(sess: Session, one_shot: bool):
        sig = filtered(sess, s)
        if fmt == "reps":
            return reps_split(sess, sig, one_shot, train_reps)
        return myo_split(sess, sig, one_shot)

    if protocol != "cross-session":
        for sess in sessions:
            yield (sess, *cut(sess, protocol == "one-shot"))
        return
    own = {sess.id: cut(sess, False) for sess in sessions}
    for sess in sessions:
        others = [o for o in sessions if o.id != sess.id and participant(o.id) == participant(sess.id)]
        if not others:
            continue
        train_parts = [p for o in others for p in own[o.id][0]]
        yield sess, train_parts, own[sess.id][1]


def training_folds(train_parts: list[Part], n_folds: int = 4) -> list[tuple[list[Part], list[Part]]]:
    """Cross-validation inside the training split only: fold k holds out the k-th of each class's parts.

    For myo-readings that is one gesture repetition out of 1-4 and a quarter
    of the rest file's training part, so choosing settings this way never
    looks at the test repetitions.
    """
    by_class: dict[int, list[np.ndarray]] = {}
    for x, label in train_parts:
        by_class.setdefault(label, []).append(x)
    pieces: dict[int, list[np.ndarray]] = {
        label: xs if len(xs) >= n_folds else [c for x in xs for c in np.array_split(x, n_folds)]
        for label, xs in by_class.items()}
    folds = []
    for k in range(n_folds):
        tr, te = [], []
        for label, xs in pieces.items():
            groups = np.array_split(np.arange(len(xs)), n_folds)
            for g, idx in enumerate(groups):
                (te if g == k else tr).extend((xs[i], label) for i in idx)
        folds.append((tr, te))
    return folds


def compute_ms_per_window(model: EdgeModel, x: np.ndarray, n_windows: int = 300) -> float:
    """Median time of one window on the streaming path: filter one step of new samples, features, classify.

    The median, so that the figure is the pipeline's cost rather than the shared machine's preemptions.
    """
    s = model.settings
    length, step = to_samples(s.window_ms, model.fs), to_samples(s.step_ms, model.fs)
    flt = StreamingFilter(model.fs, x.shape[1], s.filter)
    buf = flt(x[:length])
    times = []
    for i in range(n_windows):
        a = (length + i * step) % max(len(x) - step, 1)
        block = x[a:a + step]
        t0 = time.perf_counter()
        buf = np.concatenate((buf[len(block):], flt(block)))
        model.classifier.predict(extract(buf[None], s.features))
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1000.0)


@dataclass
class StreamPart:
    """One gesture file's test part as recorded: raw samples and each sample's label."""

    source: str
    samples: np.ndarray   # (n, n_channels), unfiltered: a live core filters as it streams
    labels: np.ndarray    # (n,) int


def myo_stream_parts(session: Session) -> list[StreamPart]:
    """Each gesture file (1..7) from the onset of its repetition 5 to its end, rests and
    transitions between repetitions included, in the recorded order of the files.

    This is the test part of SOURCE.md's split as a continuous stream (``--protocol stream``):
    the windows a live classifier sees, not only the ones inside a labelled repetition.
    """
    out = []
    for source, x in session.signals.items():
        if _is_rest_file(source):
            continue
        segs = [g for g in session.segments if g.source == source]
        first = next((g for g in segs if g.label != 0 and g.rep >= 5), None)
        if first is None:
            continue
        labels = np.zeros(len(x), dtype=np.int64)
        for g in segs:
            labels[g.start:g.stop] = g.label
        out.append(StreamPart(source, x[first.start:], labels[first.start:]))
    return out
