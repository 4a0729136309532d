"""`sleevelink hand-tracking`: seed 004's camera teleoperation as an agent.

Reads hand landmarks from a source (a file in either layout, the simulated
hand, or a live camera through MediaPipe Hands with the user's model file),
runs the pure ServoMapper on the frames' own timestamps, and publishes each
stabilised set of six servo angles as ``MM joints {servo_deg}`` to one arm's
command key. Status (seed 004's /status): source, tracking state, the servo
angles last applied, gripper open / closed, commands sent.
"""

from __future__ import annotations

import itertools
import sys
import time

from protocol.messages import RobotCommand
from runtime.mediapipe_video import model_and_camera
from runtime.service import open_agent
from runtime.tracker import paced, tracker_parser

from .landmarks import HandPose, LandmarkError, MediaPipeHands, SimHand, read_landmarks
from .servo import ServoMapper

TTL_MS = 500
# the simulated operator: reach right and up, pinch (close), part, pinch (open), rest
SIM_SCRIPT = [(1.0, HandPose()), (1.5, HandPose(palm_x=0.62, palm_y=0.42, rotation_deg=20.0)),
              (0.5, HandPose(palm_x=0.62, palm_y=0.42, rotation_deg=20.0, pinch=True)),
              (0.5, HandPose(palm_x=0.62, palm_y=0.42, rotation_deg=20.0)),
              (0.5, HandPose(palm_x=0.62, palm_y=0.42, rotation_deg=20.0, pinch=True)),
              (1.0, HandPose())]


def open_source(spec: str, fps: float):
    """file:PATH (long or wide, told by the header), sim, or mediapipe:MODEL[@CAMERA]."""
    kind, _, arg = spec.partition(":")
    if kind == "file" and arg:
        return read_landmarks(arg, fps)[1]
    if kind == "sim":
        return SimHand(SIM_SCRIPT, fps=fps, dropout=0.02).frames()
    if kind == "mediapipe" and arg:
        return MediaPipeHands(*model_and_camera(arg)).frames()
    raise LandmarkError(f"--source {spec!r}: expected file:PATH, sim or mediapipe:MODEL[@CAMERA]")


def main(argv: list[str] | None = None) -> int:
    p = tracker_parser("sleevelink hand-tracking", "Hand landmarks -> seed 004's six servo angles -> MM joints for an arm.",
                       "cam1", "file:PATH (long or wide CSV), sim, or mediapipe:MODEL[@CAMERA]",
                       "frame rate of a file or the simulated hand")
    args = p.parse_args(argv)
    try:
        frames = open_source(args.source, args.fps)
    except LandmarkError as e:
        print(f"sleevelink hand-tracking: {e}", file=sys.stderr)
        return 2
    agent = open_agent("camera", args)
    mapper = ServoMapper()
    pub = agent.publisher(agent.keys.robot_cmd(args.robot))
    seq = itertools.count(1)
    state = {"tracking": "starting", "frames": 0, "hand_frames": 0}

    def status() -> dict:
        return {"source": args.source, "robot": args.robot, **state, "servo_deg": [round(v, 2) for v in mapper.applied],
                "gripper": "closed" if mapper.closed else "open", "commands": mapper.sent}

    agent.status_extra = status
    for t, lm in paced(agent, frames, args.speed):
        state["frames"] += 1
        state["hand_frames"] += lm is not None
        state["tracking"] = "hand" if lm is not None else "lost"
        try:
            servo = mapper.step(t, lm)
        except ValueError as e:  # a degenerate hand from a tracker: skip the frame, say why
            agent.log.warning("frame at %.3f s: %s", t, e)
            continue
        if servo is not None:
            now = time.time_ns()
            pub.put(RobotCommand(seq=next(seq), t_ns=now, ctype="MM", name="joints",
                                 args={"servo_deg": [float(v) for v in servo]}, ttl_ms=TTL_MS,
                                 source=agent.id, decision_t_ns=now))
    state["tracking"] = "ended"
    return agent.run_forever()
