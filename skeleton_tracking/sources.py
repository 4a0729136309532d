"""Sources of skeleton frames: a simulated person's arm, a CSV replay, live MediaPipe Pose.

A source yields ``(t_s, joints)``: joints a dict of the five JOINT_NAMES to 3-D positions
(metres, y up, origin the torso), or None when tracking was lost in that frame.

CSV: a header ``t, shoulder_x, shoulder_y, shoulder_z, elbow_x, ..., torso_z``; a row
with empty cells is a frame without a skeleton. Problems are one line,
``file:line: field: problem``.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from runtime.mediapipe_video import MediaPipeVideo

from .angles import JOINT_NAMES

Frame = tuple[float, "dict[str, np.ndarray] | None"]
COLUMNS = ("t", *(f"{j}_{a}" for j in JOINT_NAMES for a in "xyz"))
# MediaPipe Pose landmark indices (33-point model): the right arm, and the hips for the torso
POSE_INDEX = {"shoulder": (12,), "elbow": (14,), "wrist": (16,), "hand": (20,), "torso": (23, 24)}


class SkeletonError(ValueError):
    """A skeleton file or source that cannot be read; the message names file, line and field."""


def read_skeleton(path: str | Path) -> list[Frame]:
    path = Path(path)
    try:
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise SkeletonError(f"{path}: {e.strerror}") from None
    if not rows or tuple(c.strip() for c in rows[0]) != COLUMNS:
        raise SkeletonError(f"{path}:1: header: expected {','.join(COLUMNS)}")
    frames: list[Frame] = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(COLUMNS):
            raise SkeletonError(f"{path}:{line}: row: {len(row)} cells, expected {len(COLUMNS)}")
        values = []
        for name, cell in zip(COLUMNS, row):
            if name != "t" and not cell.strip():
                values.append(None)
                continue
            try:
                values.append(float(cell))
            except ValueError:
                raise SkeletonError(f"{path}:{line}: {name}: {cell!r} is not a number") from None
        t, coords = values[0], values[1:]
        if any(v is None for v in coords):
            frames.append((t, None))
            continue
        xyz = np.array(coords, float).reshape(len(JOINT_NAMES), 3)
        frames.append((t, dict(zip(JOINT_NAMES, xyz))))
    return frames


def write_skeleton(path: str | Path, frames: list[Frame]) -> None:
    with Path(path).open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for t, joints in frames:
            cells = ([""] * (len(COLUMNS) - 1) if joints is None
                     else [f"{v:.6f}" for j in JOINT_NAMES for v in joints[j]])
            w.writerow([f"{t:.6f}", *cells])


class SimArm:
    """A simulated person's right arm: the shoulder swings in flexion and abduction, the
    elbow bends, with Gaussian tracking noise (m) on every joint and dropouts (frames lost
    with probability ``dropout``)."""

    def __init__(self, seconds: float = 5.0, fps: float = 30.0, noise_m: float = 0.005,
                 dropout: float = 0.05, seed: int = 0, upper_m: float = 0.30, fore_m: float = 0.27,
                 hand_m: float = 0.08):
        self.seconds, self.fps, self.noise, self.dropout = seconds, fps, noise_m, dropout
        self.rng = np.random.default_rng(seed)
        self.lengths = (upper_m, fore_m, hand_m)

    def pose(self, t: float) -> dict[str, np.ndarray]:
        """Noise-free joints at time t: flexion 0.3-0.9 rad, abduction 0.2-0.8, elbow bend 0.2-1.2."""
        upper, fore, hand = self.lengths
        flex = 0.6 + 0.3 * math.sin(2 * math.pi * t / 4.0)
        abd = 0.5 + 0.3 * math.sin(2 * math.pi * t / 5.0)
        bend = 0.7 + 0.5 * math.sin(2 * math.pi * t / 3.0)
        sh = np.array([0.2, 0.45, 0.0])
        u = np.array([math.cos(flex) * math.cos(abd), -math.sin(flex), math.cos(flex) * math.sin(abd)])
        e = sh + upper * u
        # the forearm turns from the upper arm's direction by the bend, in the arm's vertical plane
        side = np.cross(u, [0.0, 1.0, 0.0])
        side /= np.linalg.norm(side)
        f = math.cos(bend) * u + math.sin(bend) * np.cross(side, u)
        w = e + fore * f
        return {"shoulder": sh, "elbow": e, "wrist": w, "hand": w + hand * f, "torso": np.zeros(3)}

    def frames(self) -> Iterator[Frame]:
        for i in range(int(self.seconds * self.fps)):
            t = i / self.fps
            if self.rng.random() < self.dropout:
                yield t, None
                continue
            yield t, {k: v + self.rng.normal(0.0, self.noise, 3) for k, v in self.pose(t).items()}


def result_joints(result) -> dict[str, np.ndarray] | None:
    """The first person of a MediaPipe ``PoseLandmarkerResult`` (``pose_world_landmarks``,
    metres, y down, origin the hips) as joints in this package's frame (y up, origin the
    torso), or None without a person."""
    people = getattr(result, "pose_world_landmarks", None) or []
    if not people:
        return None
    marks = people[0]
    if len(marks) < 33:
        raise SkeletonError(f"mediapipe: a pose with {len(marks)} landmarks, expected 33")
    xyz = np.array([(m.x, -m.y, m.z) for m in marks], float)  # y down → y up
    joints = {name: xyz[list(idx)].mean(axis=0) for name, idx in POSE_INDEX.items()}
    torso = joints["torso"]
    return {name: v - torso for name, v in joints.items()}


class MediaPipePose:
    """Live frames from a camera through MediaPipe's PoseLandmarker (video mode, one person).
    The model file (``pose_landmarker_*.task``) is the user's: this machine downloads no models."""

    def __init__(self, model_path: str, camera: int | str = 0):
        def make(vision, base):
            return vision.PoseLandmarker.create_from_options(vision.PoseLandmarkerOptions(
                base_options=base, running_mode=vision.RunningMode.VIDEO, num_poses=1))
        self.video = MediaPipeVideo(model_path, camera, make, SkeletonError, "a pose_landmarker .task")

    def frames(self) -> Iterator[Frame]:
        return self.video.frames(result_joints)
