"""The ROS 2 rover core with plain inputs and a synthetic clock: guard, deadman, e-stop,
procedures closed on odometry, the scan's REP-117 values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol.messages import Estop, RobotCommand
from robot_agents.rover_ros2 import Ros2RoverCore, scan_points

MS = 1_000_000
STEP = 20 * MS


def wall_scan(core: Ros2RoverCore, d: float, now: int, behind: float = math.inf) -> None:
    a = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    r = np.where(np.abs(a) <= math.radians(60), d / np.cos(a), np.inf)
    r = np.where(np.abs(a) >= math.radians(150), behind / np.abs(np.cos(a)), r)
    core.scan(r, -math.pi, 2 * math.pi / 360, 0.12, 12.0, now)


def vj(seq: int, t: int, lin: float, ang: float = 0.0) -> RobotCommand:
    return RobotCommand(seq=seq, t_ns=t, ctype="VJ", name="drive", args={"linear": lin, "angular": ang},
                        source="test", ttl_ms=500)


class Robot:
    """The robot side: integrates the core's twist into odometry, reports a fixed wall."""

    def __init__(self, wall: float):
        self.core = Ros2RoverCore("r1")
        self.core.dt = STEP / 1e9
        self.t = 1_000 * MS
        self.wall = wall
        self.x = self.y = self.yaw = 0.0

    def step(self, n: int = 1):
        out = []
        for _ in range(n):
            self.t += STEP
            v, w = self.core.twist
            self.yaw += w * STEP / 1e9
            self.x += v * STEP / 1e9 * math.cos(self.yaw)
            self.y += v * STEP / 1e9 * math.sin(self.yaw)
            wall_scan(self.core, self.wall - self.x, self.t)
            self.core.odometry(self.x, self.y, self.yaw, v, w, self.t)
            self.core.control_step(self.t)
            out.append((self.t, self.core.cmd_vel(self.t)))
        return out


def test_wall_ahead_blocks_and_far_wall_drives():
    near = Robot(0.3)
    near.core.handle(vj(1, near.t, 0.5), near.t)
    assert all(tw == (0.0, 0.0) for _, tw in near.step(10))
    assert near.core.guard_trips == 1
    far = Robot(5.0)
    for i in range(40):
        far.core.handle(vj(i + 1, far.t, 0.5), far.t)
        far.step(2)
    assert far.core.twist[0] == pytest.approx(0.5)


def test_deadman_zero_twist_within_deadman_plus_one_step():
    r = Robot(5.0)
    for i in range(20):
        last = r.t
        r.core.handle(vj(i + 1, last, 0.5), last)
        r.step(2)
    out = r.step(60)
    first_zero = next(t for t, tw in out if tw == (0.0, 0.0))
    assert 300 * MS < first_zero - last <= 300 * MS + STEP
    assert any(tw is None for _, tw in out), "an idle rover leaves cmd_vel alone after the zero tail"


def test_blind_without_scan_and_estop_zeroes_at_once():
    core = Ros2RoverCore("r1")
    core.handle(vj(1, 10 * MS, 0.5), 10 * MS)
    core.control_step(20 * MS)
    assert core.twist == (0.0, 0.0) and core.guard == "obstacle_front"  # no scan yet: blind
    r = Robot(5.0)
    for i in range(20):
        r.core.handle(vj(i + 1, r.t, 0.5), r.t)
        r.step(2)
    assert r.core.twist[0] > 0
    r.core.estop(Estop(engaged=True, source="t"), r.t)
    assert r.core.twist == (0.0, 0.0)
    r.core.handle(vj(99, r.t, 0.5), r.t)
    assert r.core.gate.counters.estop_blocked == 1


def test_turn_closes_on_odometry():
    r = Robot(50.0)
    r.core.handle(RobotCommand(seq=1, t_ns=r.t, ctype="SP", name="turn_left_90", source="t"), r.t)
    events = []
    for _ in range(400):
        r.step()
        events += r.core._flush()
        if r.core.activity is None:
            break
    assert r.core.activity is None
    assert abs(math.degrees(r.yaw) - 90) < 3


def test_rep117_scan_values():
    pts, hit = scan_points([1.0, math.inf, -math.inf, math.nan, 0.01], 0.0, 0.1, 0.12, 12.0)
    assert len(pts) == 3 and list(hit) == [True, False, True]
    assert pts[1][0] == pytest.approx(12.0 * math.cos(0.1))


def test_cliff_range_sensors_feed_the_ledge_guard():
    r = Robot(5.0)
    r.core.cliff("front", 0.1, r.t)          # flat floor
    for i in range(20):
        r.core.handle(vj(i + 1, r.t, 0.5), r.t)
        r.core.cliff("front", 0.1, r.t)
        r.step(2)
    assert r.core.twist[0] > 0
    r.core.cliff("front", math.inf, r.t)     # no floor in range ahead: a drop
    r.core.handle(vj(99, r.t, 0.5), r.t)
    r.step(1)
    assert r.core.twist[0] == 0.0 and r.core.guard == "ledge_front"
    r.core.handle(vj(100, r.t, -0.2), r.t)   # backing away from the edge is allowed
    r.step(1)
    assert r.core.twist[0] < 0
