"""A picture of a rover world at the bridge moment (rover A crossing over rover B), for the docs.

    python -m robot_agents.snapshot [--world field_day.yaml] [-o docs/field-day.png]

Renders with PyBullet's software renderer in DIRECT mode, so it needs no display.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from PIL import Image

from .rover import AXLE_HEIGHT, URDF
from .world import World

# where the field-day world puts the two rovers when A is on B (robot_agents/worlds/field_day.yaml)
BRIDGE_POSES = {"rover2": ((3.21, 2.02, 0.0), 90.0), "rover1": ((3.30, 1.95, 0.16), 0.0)}


def render(world_file: str, width: int = 960, height: int = 540) -> np.ndarray:
    world = World.load(world_file)
    p = world.p
    for (x, y, z), yaw in BRIDGE_POSES.values():
        p.loadURDF(str(URDF), [x, y, z + AXLE_HEIGHT], p.getQuaternionFromEuler((0, 0, math.radians(yaw))))
    view = p.computeViewMatrix(cameraEyePosition=[1.4, -0.6, 1.5], cameraTargetPosition=[3.4, 1.9, 0.1],
                               cameraUpVector=[0, 0, 1])
    proj = p.computeProjectionMatrixFOV(fov=50, aspect=width / height, nearVal=0.1, farVal=40)
    _, _, rgba, _, _ = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER,
                                        lightDirection=[-1, -2, 4], shadow=1)
    return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m robot_agents.snapshot", description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="field_day.yaml")
    ap.add_argument("-o", "--out", default="docs/field-day.png")
    args = ap.parse_args(argv)
    Image.fromarray(render(args.world)).save(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
