"""`sleevelink skeleton`: seed 001's skeleton input as an agent.

Reads a person's arm joints from a source (a skeleton CSV file, the simulated arm, or a
live camera through MediaPipe Pose with the user's model file), steps the pure
JointMimic on the frames' own timestamps, and publishes each desired trajectory sample
as ``MM human_arm {angles, rates, accelerations}`` to one arm's command key: the arm
maps the angles onto its joints (robot_agents/arm.py). A lost frame sends the last
valid angles at zero speed, so the arm holds. Status: source, tracking state (arm,
lost, ended), frames, lost frames, the last angles in degrees, commands sent.
"""

from __future__ import annotations

import itertools
import math
import sys
import time

from protocol.frames import HUMAN_ARM_ANGLES
from protocol.messages import RobotCommand
from runtime.mediapipe_video import model_and_camera
from runtime.service import open_agent
from runtime.tracker import paced, tracker_parser

from .angles import Desired, JointMimic
from .sources import MediaPipePose, SimArm, SkeletonError, read_skeleton

TTL_MS = 500


# source kind -> (takes an argument after ':', frames from (argument, fps))
SOURCES = {
    "file": (True, lambda path, _fps: read_skeleton(path)),
    "sim": (False, lambda _arg, fps: SimArm(fps=fps).frames()),
    "mediapipe": (True, lambda arg, _fps: MediaPipePose(*model_and_camera(arg)).frames()),
}


def open_source(spec: str, fps: float):
    """file:PATH (times from the file), sim (at ``fps``), or mediapipe:MODEL[@CAMERA]."""
    kind, _, arg = spec.partition(":")
    takes_arg, frames = SOURCES.get(kind, (None, None))
    if frames is None or takes_arg != bool(arg):
        raise SkeletonError(f"--source {spec!r}: expected file:PATH, sim or mediapipe:MODEL[@CAMERA]")
    return frames(arg, fps)


def human_arm_command(d: Desired, seq: int, now_ns: int, source: str) -> RobotCommand:
    """One desired trajectory sample as the arm's MM human_arm command."""
    return RobotCommand(seq=seq, t_ns=now_ns, ctype="MM", name="human_arm",
                        args={"angles": [float(v) for v in d.q], "rates": [float(v) for v in d.qd],
                              "accelerations": [float(v) for v in d.qdd]},
                        ttl_ms=TTL_MS, source=source, decision_t_ns=now_ns)


def main(argv: list[str] | None = None) -> int:
    p = tracker_parser("sleevelink skeleton", "A person's arm joints -> seed 001's angles -> MM human_arm for an arm.",
                       "skel1", "file:PATH (skeleton CSV), sim, or mediapipe:MODEL[@CAMERA]", "frame rate of the simulated arm")
    args = p.parse_args(argv)
    try:
        frames = open_source(args.source, args.fps)
    except SkeletonError as e:
        print(f"sleevelink skeleton: {e}", file=sys.stderr)
        return 2
    agent = open_agent("skeleton", args)
    mimic = JointMimic()
    pub = agent.publisher(agent.keys.robot_cmd(args.robot))
    seq = itertools.count(1)
    state = {"tracking": "starting", "frames": 0, "commands": 0}

    def status() -> dict:
        last = mimic.last
        return {"source": args.source, "robot": args.robot, **state, "lost_frames": mimic.lost_frames,
                "angles_deg": {} if last is None else {n: round(math.degrees(v), 1) for n, v in zip(HUMAN_ARM_ANGLES, last.q)}}

    agent.status_extra = status
    for t, joints in paced(agent, frames, args.speed):
        state["frames"] += 1
        state["tracking"] = "arm" if joints is not None else "lost"
        try:
            desired = mimic.step(t, joints)
        except ValueError as e:  # a degenerate skeleton from a tracker: skip the frame, say why
            agent.log.warning("frame at %.3f s: %s", t, e)
            continue
        if desired is not None:
            pub.put(human_arm_command(desired, next(seq), time.time_ns(), agent.id))
            state["commands"] += 1
    state["tracking"] = "ended"
    return agent.run_forever()
