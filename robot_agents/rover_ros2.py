"""The rover's core for a real robot reached over ROS 2: the same guarded autonomy,
the robot's own sensors instead of PyBullet.

It is RoverCore (rover.py) with the world swapped: the command gate, deadman,
e-stop, VJ guard, stored procedures and point-to-goal are RoverCore's own code;
what changes is where the readings come from and where the velocity goes.

- ``scan(...)``: a ``sensor_msgs/LaserScan``. Its returns, placed in the base
  frame (the laser at the base origin, x forward), give the guard's nearest
  obstacle ahead and behind within the corridor the body sweeps
  (``|y| <= half_width``), as the simulated IR rays do. REP-117: ``+inf`` is no
  return (clear), ``-inf`` a return closer than range_min (an obstacle at 0),
  NaN and out-of-range values are ignored. No scan yet, or none for
  ``scan_timeout_ms``: the guard is blind and refuses motion it cannot see
  (forward and back).
- ``cliff(side, range, ...)``: a downward ``sensor_msgs/Range`` at the front or
  back edge (optional topics; a planar LaserScan cannot see a drop): a range
  beyond the floor distance plus LEDGE_DROP (or ``+inf``: no floor in range) is a
  ledge on that side, as the simulated ledge rays see it; a cliff sensor that
  went silent for ``scan_timeout_ms`` reads as a ledge.
- ``odometry(...)``: a ``nav_msgs/Odometry`` pose and twist: the pose the
  procedures and the planner close on. The scan's returns are mapped into the
  occupancy grid at that pose while a procedure or goal runs.
- ``cmd_vel(now_ns)``: the ``geometry_msgs/Twist`` (linear.x, angular.z) to send,
  every control step while a command drives it and for ``ZERO_TAIL_S`` after
  (so a lossy link still gets a zero), then None: an idle agent leaves
  ``/cmd_vel`` to others.

A real base brakes less predictably than the simulated one and the laser is
not the bumper, so the guard's stopping distance adds a stop zone (Nav2's
collision monitor calls it that): trip when the nearest return ahead is
closer than ``stop_zone + v t_react + v^2 / (2 a)``.

Every input is stamped by the caller (receipt time on the shell's clock), so
the core never reads a clock and a recorded sequence replays to the same
twists.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .base import RobotCore
from .params import RobotParams, param
from .rover import RoverCore, stop_distance
from .rover_map import OccupancyGrid
from .rover_odometry import wrap
from .rover_sensors import DECK_HALF_WIDTH, LEDGE_DROP, Reading

CONTROL_HZ = 50.0
ZERO_TAIL_S = 0.5
MAP_HALF_M = 25.0


class OdometryTrack:
    """The robot's own odometry as RoverCore's procedures read it (x, y, yaw, v, w, distance)."""

    def __init__(self) -> None:
        self.x = self.y = self.yaw = self.v = self.w = 0.0
        self.distance = 0.0
        self.t_ns: int | None = None

    def update(self, x: float, y: float, yaw: float, v: float, w: float, t_ns: int) -> None:
        if self.t_ns is not None:
            self.distance += math.hypot(x - self.x, y - self.y)
        self.x, self.y, self.yaw, self.v, self.w, self.t_ns = x, y, wrap(yaw), v, w, t_ns


def scan_points(ranges, angle_min: float, angle_increment: float,
                range_min: float, range_max: float) -> tuple[np.ndarray, np.ndarray]:
    """(points (n, 2) in the laser frame, hit flags (n,)) of a LaserScan, REP-117 aware.

    +inf rays are kept as misses at range_max (free space for the map); -inf as hits at 0."""
    r = np.asarray(ranges, dtype=np.float64)
    a = angle_min + angle_increment * np.arange(len(r))
    hit = np.isfinite(r) & (r >= range_min) & (r <= range_max)
    too_close = np.isneginf(r)
    miss = np.isposinf(r)
    use = hit | too_close | miss
    rr = np.where(too_close, 0.0, np.where(miss, range_max, r))[use]
    a = a[use]
    pts = np.stack([rr * np.cos(a), rr * np.sin(a)], axis=1)
    return pts, (hit | too_close)[use]


@dataclass(frozen=True)
class Ros2RoverParams(RobotParams):
    max_linear: float = param(0.5, "m/s (VJ speeds above are clamped)", 0.0, 5.0, open_lo=True)
    max_angular: float = param(1.5, "rad/s", 0.0, 5.0, open_lo=True)
    stop_zone: float = param(0.35, "guard distance from the laser added to the braking distance, m",
                             0.0, 5.0, open_lo=True, metavar="M")
    half_width: float = param(DECK_HALF_WIDTH, "half the body's width: the corridor the guard watches, m",
                              0.0, 2.0, open_lo=True, metavar="M")
    cliff_floor_m: float = param(0.1, "what a cliff Range sensor reads on flat floor, m", 0.0, 2.0,
                                 open_lo=True, metavar="M")
    scan_timeout_ms: float = param(500.0, "no LaserScan for this long: the guard is blind and blocks motion",
                                   0.0, 600_000.0, open_lo=True, metavar="N")
    odom_timeout_ms: float = param(500.0, "no Odometry for this long: a running procedure or goal fails",
                                   0.0, 600_000.0, open_lo=True, metavar="N")


class Ros2RoverCore(RoverCore):
    kind = "rover"
    default_world = ""
    dt = 1.0 / CONTROL_HZ
    mirrors_peers = False
    Params = Ros2RoverParams

    def __init__(self, rid: str, world=None, params: Ros2RoverParams | None = None):
        if world:
            raise ValueError("a ROS 2 rover's world is the one its topics come from: no --world")
        RobotCore.__init__(self, rid, params)
        prm = self.params
        self.max_linear, self.max_angular = prm.max_linear, prm.max_angular
        self.stop_zone, self.half_width = prm.stop_zone, prm.half_width
        self.scan_timeout_ns = int(prm.scan_timeout_ms * 1e6)
        self.odom_timeout_ns = int(prm.odom_timeout_ms * 1e6)
        self.odom = OdometryTrack()
        self.grid = OccupancyGrid((-MAP_HALF_M, -MAP_HALF_M), (MAP_HALF_M, MAP_HALF_M))
        self.peers: dict[str, int] = {}
        self._init_control()
        self.twist = (0.0, 0.0)
        self._moving_until_ns = 0
        self._scan: tuple[np.ndarray, np.ndarray] | None = None
        self._scan_rx_ns: int | None = None
        self.scans = self.odoms = 0
        self.cliff_floor_m = prm.cliff_floor_m
        self._cliffs: dict[str, tuple[bool, int]] = {}   # side -> (drop seen, receipt ns), sides in use
        self.true_pos, self.true_rpy = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        self.reading = self._blind()

    # -- inputs from the robot ----------------------------------------------
    def scan(self, ranges, angle_min: float, angle_increment: float, range_min: float,
             range_max: float, now_ns: int) -> None:
        self._scan = scan_points(ranges, angle_min, angle_increment, range_min, range_max)
        self._scan_rx_ns = now_ns
        self.scans += 1
        self.reading = self._read(now_ns)

    def cliff(self, side: str, range_m: float, now_ns: int) -> None:
        """A downward range at the ``front`` or ``back`` edge."""
        drop = not math.isfinite(range_m) or range_m > self.cliff_floor_m + LEDGE_DROP
        self._cliffs[side] = (drop if not math.isnan(range_m) else True, now_ns)
        self.reading = self._read(now_ns)

    def odometry(self, x: float, y: float, yaw: float, v: float, w: float, now_ns: int) -> None:
        self.odom.update(x, y, yaw, v, w, now_ns)
        self.odoms += 1

    def _blind(self) -> Reading:
        return Reading(0.0, 0.0, False, False, [])

    def _read(self, now_ns: int) -> Reading:
        if self._scan is None or now_ns - self._scan_rx_ns > self.scan_timeout_ns:
            return self._blind()
        pts, hits = self._scan
        near = pts[hits & (np.abs(pts[:, 1]) <= self.half_width)]
        ahead, behind = near[near[:, 0] >= 0, 0], -near[near[:, 0] < 0, 0]
        return Reading(float(ahead.min()) if len(ahead) else math.inf,
                       float(behind.min()) if len(behind) else math.inf,
                       self._ledge("front", now_ns), self._ledge("back", now_ns), [])

    def _ledge(self, side: str, now_ns: int) -> bool:
        if side not in self._cliffs:
            return False          # no cliff sensor on this side
        drop, t = self._cliffs[side]
        return drop or now_ns - t > self.scan_timeout_ns

    # -- RoverCore's world hooks ----------------------------------------------
    def _stop_distance(self, v: float) -> float:
        return self.stop_zone + stop_distance(v)

    def _sense(self, now_ns: int) -> None:
        self.reading = self._read(now_ns)
        self.true_pos, self.true_rpy = (self.odom.x, self.odom.y, 0.0), (0.0, 0.0, self.odom.yaw)
        stale = self.odom.t_ns is None or now_ns - self.odom.t_ns > self.odom_timeout_ns
        if self.activity is not None and stale:
            self._end_activity(f"failed: no odometry for {self.odom_timeout_ns / 1e6:.0f} ms")
            self.vj = (0.0, 0.0)

    def _advance(self) -> None:
        """The robot moves by itself; nothing to step."""

    def _drive(self, v: float, w: float) -> None:
        self.twist = (float(v), float(w))

    def _map(self) -> None:
        if self._scan is None:
            return
        pts, hits = self._scan
        c, s = math.cos(self.odom.yaw), math.sin(self.odom.yaw)
        world = pts @ np.array([[c, s], [-s, c]]) + np.array([self.odom.x, self.odom.y])
        origins = np.tile([self.odom.x, self.odom.y], (len(world), 1))
        self.grid.add_rays(origins, world, hits)

    # -- outputs ---------------------------------------------------------------
    def cmd_vel(self, now_ns: int) -> tuple[float, float] | None:
        """The Twist (linear.x, angular.z) to publish now, or None when idle long enough.

        Active (a VJ stream, a procedure or goal, or any motion) means publish, zeros
        included: a guard holding the rover still is an answer too."""
        if self.mode == "vj" or self.activity is not None or self.twist != (0.0, 0.0):
            self._moving_until_ns = now_ns + int(ZERO_TAIL_S * 1e9)
            return self.twist
        return self.twist if now_ns <= self._moving_until_ns else None

    def perception(self, now_ns: int):
        return None

    def set_peer(self, peer_id: str, kind: str, pose: tuple) -> None:
        """Real robots see each other with their own sensors."""

    def state_fields(self) -> dict[str, Any]:
        o = self.odom
        return {
            "mode": self.mode,
            "pose": (o.x, o.y, 0.0, 0.0, 0.0, o.yaw),
            "velocity": (o.v, o.w),
            "guard": self.guard,
            "extra": {
                "backend": "ros2",
                "ir_front_m": _finite(self.reading.ir_front),
                "ir_back_m": _finite(self.reading.ir_back),
                "cmd_vel": list(self.twist),
                "activity": getattr(self.activity, "name", ""),
            },
        }

    def status_fields(self) -> dict[str, Any]:
        return {"guard_trips": self.guard_trips, "vj": list(self.vj), "vj_guard": self.vj_guard,
                "activity": getattr(self.activity, "name", ""), "cmd_vel": list(self.twist),
                "scans": self.scans, "odometry_msgs": self.odoms,
                "ir_front_m": _finite(self.reading.ir_front), "ir_back_m": _finite(self.reading.ir_back),
                "odom_distance_m": round(self.odom.distance, 3),
                "scan_age_ms": None if self._scan_rx_ns is None else round((self.now_ns - self._scan_rx_ns) / 1e6, 1)}


def _finite(v: float) -> float | None:
    return round(v, 3) if math.isfinite(v) else None
