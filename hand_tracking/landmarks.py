"""Sources of MediaPipe's 21 hand landmarks: files in the two layouts people save, a simulated
hand, and a live MediaPipe Hands adapter.

A source yields frames ``(t_s, landmarks)``: landmarks a (21, 3) array of x, y
(normalised to the image, y down) and z (relative depth), or None when no hand was
tracked in that frame.

Files (CSV, a header line):

- long: one row per landmark, columns ``frame, hand, landmark, x, y, z`` (MediaPipe's
  landmark index 0..20; ``hand`` 0 is the one used, as seed 004 tracks one hand);
  a frame number with no rows is a frame without a hand;
- wide: one row per frame, columns ``x0, y0, z0, ..., x20, y20, z20`` (an optional
  ``frame`` column first); empty cells are a frame without a hand.

Frames are ``1 / fps`` apart (seed 004's camera: 30 fps). Problems are one line,
``file:line: field: problem``.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from runtime.mediapipe_video import MediaPipeVideo

from .servo import N_LANDMARKS

Frame = tuple[float, "np.ndarray | None"]
LONG_COLUMNS = ("frame", "hand", "landmark", "x", "y", "z")
WIDE_COLUMNS = tuple(f"{a}{i}" for i in range(N_LANDMARKS) for a in "xyz")


class LandmarkError(ValueError):
    """A landmark file or source that cannot be read; the message names file, line and field."""


def layout_of(header: list[str]) -> str:
    cols = [c.strip() for c in header]
    if tuple(cols) == LONG_COLUMNS:
        return "long"
    if tuple(cols) == WIDE_COLUMNS or (cols[:1] == ["frame"] and tuple(cols[1:]) == WIDE_COLUMNS):
        return "wide"
    raise ValueError(f"header {','.join(cols[:8])}{'...' if len(cols) > 8 else ''} is neither long "
                     f"({','.join(LONG_COLUMNS)}) nor wide (x0,y0,z0..x20,y20,z20)")


def read_landmarks(path: str | Path, fps: float = 30.0) -> tuple[str, list[Frame]]:
    """(layout, frames) of a CSV file in either layout."""
    path = Path(path)
    try:
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise LandmarkError(f"{path}: {e.strerror}") from None
    if not rows:
        raise LandmarkError(f"{path}:1: header: the file is empty")
    try:
        layout = layout_of(rows[0])
    except ValueError as e:
        raise LandmarkError(f"{path}:1: header: {e}") from None
    frames = (_long if layout == "long" else _wide)(path, rows[0], rows[1:])
    return layout, [(k / fps, lm) for k, lm in enumerate(frames)]


def _number(path: Path, line: int, field: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise LandmarkError(f"{path}:{line}: {field}: expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise LandmarkError(f"{path}:{line}: {field}: {text!r} is not finite")
    return v


def _long(path: Path, header: list[str], rows: list[list[str]]) -> list[np.ndarray | None]:
    by_frame: dict[int, np.ndarray] = {}
    seen: dict[int, set] = {}
    for i, row in enumerate(rows, start=2):
        if not row:
            continue
        if len(row) != len(LONG_COLUMNS):
            raise LandmarkError(f"{path}:{i}: row: expected {len(LONG_COLUMNS)} columns, got {len(row)}")
        frame, hand, mark = (_integer(path, i, c, v) for c, v in zip(LONG_COLUMNS[:3], row[:3]))
        if frame < 0:
            raise LandmarkError(f"{path}:{i}: frame: {frame} is negative")
        if not 0 <= mark < N_LANDMARKS:
            raise LandmarkError(f"{path}:{i}: landmark: {mark} is not 0..{N_LANDMARKS - 1}")
        if hand != 0:
            continue  # one hand is tracked (seed 004: max_num_hands = 1)
        xyz = [_number(path, i, c, v) for c, v in zip("xyz", row[3:])]
        if mark in seen.setdefault(frame, set()):
            raise LandmarkError(f"{path}:{i}: landmark: {mark} appears twice in frame {frame}")
        seen[frame].add(mark)
        by_frame.setdefault(frame, np.full((N_LANDMARKS, 3), np.nan))[mark] = xyz
    if not by_frame:
        raise LandmarkError(f"{path}:2: frame: no landmarks of hand 0")
    for frame, marks in seen.items():
        if len(marks) != N_LANDMARKS:
            missing = sorted(set(range(N_LANDMARKS)) - marks)
            raise LandmarkError(f"{path}: frame {frame}: landmark: missing {missing}")
    return [by_frame.get(k) for k in range(max(by_frame) + 1)]


def _wide(path: Path, header: list[str], rows: list[list[str]]) -> list[np.ndarray | None]:
    skip = 1 if header[0].strip() == "frame" else 0
    out: list[np.ndarray | None] = []
    for i, row in enumerate(rows, start=2):
        if not row:
            continue
        cells = row[skip:]
        if len(cells) != len(WIDE_COLUMNS):
            raise LandmarkError(f"{path}:{i}: row: expected {len(WIDE_COLUMNS)} landmark columns, got {len(cells)}")
        if all(not c.strip() for c in cells):
            out.append(None)  # no hand in this frame
            continue
        values = [_number(path, i, col, c) for col, c in zip(WIDE_COLUMNS, cells)]
        out.append(np.array(values).reshape(N_LANDMARKS, 3))
    return out


def _integer(path: Path, line: int, field: str, text: str) -> int:
    v = _number(path, line, field, text)
    if v != int(v):
        raise LandmarkError(f"{path}:{line}: {field}: expected an integer, got {text!r}")
    return int(v)


def write_landmarks(path: str | Path, frames: list[Frame], layout: str) -> None:
    """Save frames in either layout (what the simulated hand records for tests and demos)."""
    with Path(path).open("w", newline="") as f:
        w = csv.writer(f)
        if layout == "long":
            w.writerow(LONG_COLUMNS)
            for k, (_t, lm) in enumerate(frames):
                for j in range(N_LANDMARKS if lm is not None else 0):
                    w.writerow([k, 0, j, *(f"{v:.6f}" for v in lm[j])])
        elif layout == "wide":
            w.writerow(("frame", *WIDE_COLUMNS))
            for k, (_t, lm) in enumerate(frames):
                w.writerow([k, *(f"{v:.6f}" for v in lm.ravel())] if lm is not None else [k, *[""] * 63])
        else:
            raise ValueError(f"layout {layout!r}: expected long or wide")


# -- the simulated hand ---------------------------------------------------------
# A right hand facing the camera, palm frame: x across (index -> pinky), y up along the fingers.
_MCP = {5: (-0.38, 1.0), 9: (-0.12, 1.05), 13: (0.12, 1.0), 17: (0.36, 0.9)}
_FINGER = {5: (6, 7, 8), 9: (10, 11, 12), 13: (14, 15, 16), 17: (18, 19, 20)}
_THUMB = (1, 2, 3, 4)


@dataclass(frozen=True)
class HandPose:
    """What a simulated operator's hand does: the five descriptors' physical causes."""

    palm_x: float = 0.5        # palm centre in the image, normalised
    palm_y: float = 0.5
    size: float = 0.12         # wrist to middle MCP in the image (nearer the camera: larger)
    rotation_deg: float = 0.0  # roll in the image plane
    pitch_deg: float = 0.0     # tilt toward the camera
    pinch: bool = False        # thumb tip on the index tip


def hand_landmarks(pose: HandPose) -> np.ndarray:
    """The 21 landmarks of a hand in ``pose`` (a simple geometric hand, not a learned model)."""
    pts = np.zeros((N_LANDMARKS, 3))
    for mcp, (u, v) in _MCP.items():
        pts[mcp] = (u, v, 0.0)
        for k, j in enumerate(_FINGER[mcp], start=1):
            pts[j] = (u, v + 0.32 * k, 0.0)
    thumb = [(-0.45, 0.25), (-0.7, 0.45), (-0.85, 0.7), (-0.9, 0.95)]
    if pose.pinch:  # the thumb tip meets the index tip
        tip = pts[8]
        thumb = [(-0.45, 0.25), (-0.6, 0.6), (tip[0] - 0.1, tip[1] - 0.2), (tip[0] - 0.02, tip[1] - 0.03)]
    for j, (u, v) in zip(_THUMB, thumb):
        pts[j] = (u, v, 0.0)
    pitch = math.radians(pose.pitch_deg)
    y, z = pts[:, 1].copy(), pts[:, 2].copy()
    pts[:, 1], pts[:, 2] = y * math.cos(pitch), -y * math.sin(pitch) + z * math.cos(pitch)
    # palm centre at the origin, scale so wrist -> middle MCP spans ``size`` when flat
    pts -= pts[[0, 5, 9, 13, 17]].mean(axis=0) * np.array([1, 1, 0])
    scale = pose.size / math.hypot(*_MCP[9])
    c, s = math.cos(math.radians(pose.rotation_deg)), math.sin(math.radians(pose.rotation_deg))
    x, yy = pts[:, 0] * scale, -pts[:, 1] * scale  # image y grows downward: fingers point up
    out = np.stack([pose.palm_x + c * x - s * yy, pose.palm_y + s * x + c * yy, pts[:, 2] * scale], axis=1)
    return out


class SimHand:
    """A simulated hand in front of a camera: poses held or moved over segments, with
    tracking jitter and dropouts as monocular trackers have them."""

    def __init__(self, segments: list[tuple[float, HandPose]], fps: float = 30.0, jitter: float = 0.002,
                 dropout: float = 0.0, seed: int = 0):
        self.segments, self.fps, self.jitter, self.dropout = segments, fps, jitter, dropout
        self.rng = np.random.default_rng(seed)

    def frames(self) -> Iterator[Frame]:
        k = 0
        prev = self.segments[0][1]
        for duration, pose in self.segments:
            n = max(1, int(round(duration * self.fps)))
            for i in range(n):
                a = (i + 1) / n  # move linearly from the previous pose to this one
                cur = HandPose(*(p + a * (q - p) for p, q in zip(_numbers(prev), _numbers(pose))), pinch=pose.pinch)
                t = k / self.fps
                k += 1
                if self.dropout and self.rng.random() < self.dropout:
                    yield t, None
                    continue
                lm = hand_landmarks(cur) + self.jitter * self.rng.standard_normal((N_LANDMARKS, 3))
                yield t, lm
            prev = pose


def _numbers(p: HandPose) -> tuple[float, ...]:
    return (p.palm_x, p.palm_y, p.size, p.rotation_deg, p.pitch_deg)


# -- MediaPipe Hands, live -------------------------------------------------------
def result_landmarks(result) -> np.ndarray | None:
    """The first hand of a MediaPipe ``HandLandmarkerResult`` (or the legacy ``solutions.hands``
    result with ``multi_hand_landmarks``) as a (21, 3) array, or None without a hand."""
    hands = getattr(result, "hand_landmarks", None)
    if hands is None:
        legacy = getattr(result, "multi_hand_landmarks", None) or []
        hands = [h.landmark for h in legacy]
    if not hands:
        return None
    marks = hands[0]
    if len(marks) != N_LANDMARKS:
        raise LandmarkError(f"mediapipe: a hand with {len(marks)} landmarks, expected {N_LANDMARKS}")
    return np.array([(m.x, m.y, m.z) for m in marks], float)


class MediaPipeHands:
    """Live frames from a camera through MediaPipe's HandLandmarker (seed 004 §2.4.2 settings:
    video mode, one hand, detection confidence 0.5, tracking 0.3). The model file
    (``hand_landmarker.task``) is the user's: this machine downloads no models."""

    def __init__(self, model_path: str, camera: int | str = 0):
        def make(vision, base):
            return vision.HandLandmarker.create_from_options(vision.HandLandmarkerOptions(
                base_options=base, running_mode=vision.RunningMode.VIDEO, num_hands=1,
                min_hand_detection_confidence=0.5, min_tracking_confidence=0.3))
        self.video = MediaPipeVideo(model_path, camera, make, LandmarkError, "hand_landmarker.task")

    def frames(self) -> Iterator[Frame]:
        return self.video.frames(result_landmarks)
