"""The rover's simulated sensors, all PyBullet ray tests in the rover's own world.

- IR proximity (seed 000 §V: "the robot would use its IR proximity sensors to
  stop"): three rays straight ahead from the deck's front face and three straight
  back from its rear face, at the deck's left edge, centre and right edge, so they
  cover the corridor the deck sweeps when it drives.
- Ledge sensors: downward rays ahead of the front face and behind the rear face,
  at two look-ahead distances per side. A ledge is a drop seen by both
  look-aheads on one side; a slot narrower than their spacing (the seams beside
  a bridging rover) is not a ledge.
- Range fan: a wider, longer fan ahead for mapping (occupancy grid, planner).

Geometry is in the base frame (axle midpoint; see urdf/rover.urdf).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

AXLE_HEIGHT = 0.06          # base origin above the ground it stands on
DECK_FRONT = 0.20           # deck front face, x in the base frame
DECK_REAR = -0.30
DECK_HALF_WIDTH = 0.18
SENSOR_Z = 0.04             # ray origins above the base origin (0.10 above ground)
IR_RANGE = 1.0
IR_LATERAL = (0.15, 0.0, -0.15)
LEDGE_LOOKAHEAD = (0.04, 0.10)
LEDGE_LATERAL = (0.15, -0.15)
LEDGE_DROP = 0.04           # a surface this much below the wheels' ground is a drop
LEDGE_RAY = 0.6
FAN_ANGLES_DEG = tuple(range(-70, 71, 10))
FAN_RANGE = 2.5


@dataclass
class Reading:
    ir_front: float                 # nearest hit ahead, metres from the front face (IR_RANGE: none)
    ir_back: float                  # nearest hit behind, from the rear face
    ledge_front: bool
    ledge_back: bool
    ledge_points: list              # world (x, y) where a drop was seen


def _rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class RoverSensors:
    def __init__(self, world, body: int):
        self.p = world.p
        self.body = body
        local_from, local_to = [], []
        for y in IR_LATERAL:
            local_from.append((DECK_FRONT, y, SENSOR_Z))
            local_to.append((DECK_FRONT + IR_RANGE, y, SENSOR_Z))
        for y in IR_LATERAL:
            local_from.append((DECK_REAR, y, SENSOR_Z))
            local_to.append((DECK_REAR - IR_RANGE, y, SENSOR_Z))
        for sign, face in ((1, DECK_FRONT), (-1, DECK_REAR)):
            for la in LEDGE_LOOKAHEAD:
                for y in LEDGE_LATERAL:
                    x = face + sign * la
                    local_from.append((x, y, SENSOR_Z))
                    local_to.append((x, y, SENSOR_Z - LEDGE_RAY))
        self._from = np.array(local_from)
        self._to = np.array(local_to)
        fan = np.radians(FAN_ANGLES_DEG)
        self._fan_from = np.tile([DECK_FRONT, 0.0, SENSOR_Z], (len(fan), 1))
        self._fan_to = self._fan_from + np.stack([np.cos(fan), np.sin(fan), np.zeros_like(fan)], 1) * FAN_RANGE

    def _cast(self, pos, yaw, local_from, local_to):
        r = _rot(yaw)
        origin = np.asarray(pos)
        wf = local_from @ r.T + origin
        wt = local_to @ r.T + origin
        return wf, wt, self.p.rayTestBatch(wf.tolist(), wt.tolist())

    def read(self, pos, yaw: float) -> Reading:
        """One reading at the rover's true pose (pos: base origin, yaw: heading)."""
        wf, wt, hits = self._cast(pos, yaw, self._from, self._to)
        n_ir = len(IR_LATERAL)
        ir = []
        for i in range(2 * n_ir):
            body, frac = hits[i][0], hits[i][2]
            ir.append(frac * IR_RANGE if body >= 0 and body != self.body else IR_RANGE)
        ground_z = pos[2] - AXLE_HEIGHT
        first = 2 * n_ir
        drops = []
        for i in range(first, len(hits)):
            body, hit = hits[i][0], hits[i][3]
            drops.append(body < 0 or body == self.body or hit[2] < ground_z - LEDGE_DROP)
        # drops are ordered [front la0 (L, R), front la1 (L, R), back la0 (L, R), back la1 (L, R)];
        # a side is a ledge only when both its look-aheads drop, and only a ledge goes on the map
        # (a seam beside a bridging rover must not block the planner's path across it)
        nl = len(LEDGE_LATERAL)
        pairs = [(base + j, base + nl + j) for base in (0, 2 * nl) for j in range(nl)]
        ledges = [(a, b) for a, b in pairs if drops[a] and drops[b]]
        front = any(a < 2 * nl for a, _ in ledges)
        back = any(a >= 2 * nl for a, _ in ledges)
        points = [(float(wf[first + i][0]), float(wf[first + i][1])) for pair in ledges for i in pair]
        return Reading(min(ir[:n_ir]), min(ir[n_ir:]), front, back, points)

    def fan(self, pos, yaw: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
        """Range fan: origins (n, 2), end points (n, 2), hit flags (n,), hit body ids."""
        wf, wt, hits = self._cast(pos, yaw, self._fan_from, self._fan_to)
        ends, hit_flags, bodies = [], [], []
        for h, to in zip(hits, wt):
            hit = h[0] >= 0 and h[0] != self.body
            ends.append(h[3][:2] if hit else to[:2])
            hit_flags.append(hit)
            bodies.append(h[0] if hit else -1)
        return wf[:, :2], np.asarray(ends, float), np.asarray(hit_flags), bodies
