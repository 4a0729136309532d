"""The rover's stored procedures (seed 000 §IV-C, Table I) and point-to-goal (§IV-D).

Each activity is stepped once per control step with the rover core (odometry
pose ``core.odom``, sensor ``core.reading``, occupancy grid ``core.grid``,
simulated time ``core.sim_t``) and returns ``(linear, angular, status)``:
status None while running, "done", or "failed: <reason>". The core's guard
still vets every velocity an activity asks for.
"""

from __future__ import annotations

import math

from .rover_odometry import wrap

TURN_TOL = math.radians(0.25)   # settled within a quarter degree (the test bars are 3 and 5)
# Once within TURN_TOL a turn counts as arrived until the heading leaves twice that band:
# it stops at the band's edge, where IMU jitter alone would otherwise reset the settle timer
# on every other step and the turn would never report done.
TURN_RELEASE = 2 * TURN_TOL
TURN_SETTLE_S = 0.15
TURN_GAIN, TURN_MAX, TURN_MIN = 3.0, 1.5, 0.12
HEADING_GAIN, CROSS_GAIN = 3.0, 2.0


class Turn:
    """Turn in place by ``delta`` rad, closed loop on the IMU heading."""

    def __init__(self, name: str, yaw0: float, delta: float):
        self.name = name
        self.target = wrap(yaw0 + delta)
        self.settled = 0.0
        self.arrived = False

    def step(self, core):
        err = wrap(self.target - core.odom.yaw)
        self.arrived = abs(err) < (TURN_RELEASE if self.arrived else TURN_TOL)
        if self.arrived:
            self.settled += core.dt if abs(core.odom.w) < 0.05 else 0.0
            if self.settled >= TURN_SETTLE_S:
                return 0.0, 0.0, "done"
            return 0.0, 0.0, None
        self.settled = 0.0
        w = max(-TURN_MAX, min(TURN_MAX, TURN_GAIN * err))
        if abs(w) < TURN_MIN:
            w = math.copysign(TURN_MIN, err)
        return 0.0, w, None


class Dance:
    """A timed wiggle of (linear, angular, seconds) segments, open loop and guarded,
    then a closed-loop turn back to the heading it started from."""

    SEGMENTS = ((0.0, 2.0, 0.4), (0.0, -2.0, 0.8), (0.0, 2.0, 0.4),
                (0.2, 0.0, 0.5), (-0.2, 0.0, 0.5), (0.0, 3.0, 2.0))

    def __init__(self, name: str, t0: float, yaw0: float):
        self.name = name
        self.t0 = t0
        self.back = Turn(name, yaw0, 0.0)

    def step(self, core):
        t = core.sim_t - self.t0
        for v, w, d in self.SEGMENTS:
            if t < d:
                return v, w, None
            t -= d
        return self.back.step(core)


class Navigate:
    """Point-to-goal: A* on the occupancy grid from odometry, pure-pursuit following,
    replanning when the map blocks the path or the guard stops the rover."""

    LOOKAHEAD, PASSED, REPLAN_S, PROGRESS_S = 0.35, 0.25, 0.5, 1.0

    def __init__(self, name: str, core, goal_xy, tolerance: float, timeout_s: float, speed: float):
        self.name = name
        self.goal = (float(goal_xy[0]), float(goal_xy[1]))
        self.tolerance, self.speed = tolerance, speed
        self.t0 = core.sim_t
        self.deadline = core.sim_t + timeout_s
        self.path: list | None = None
        self.last_plan = self.last_check = -math.inf
        self.no_path_since: float | None = None
        self.next_progress = core.sim_t + self.PROGRESS_S
        self.best = math.inf
        self.best_t = core.sim_t

    def remaining(self, core) -> float:
        return math.hypot(self.goal[0] - core.odom.x, self.goal[1] - core.odom.y)

    def _replan(self, core) -> None:
        self.last_plan = core.sim_t
        self.path = core.grid.plan((core.odom.x, core.odom.y), self.goal)
        if self.path is None:
            self.no_path_since = self.no_path_since if self.no_path_since is not None else core.sim_t
        else:
            self.no_path_since = None

    def step(self, core):
        left = self.remaining(core)
        if left <= self.tolerance:
            return 0.0, 0.0, "done"
        if core.sim_t > self.deadline:
            return 0.0, 0.0, f"failed: timeout after {core.sim_t - self.t0:.0f} s, {left:.2f} m from the goal"
        if left < self.best - 0.05:
            self.best, self.best_t = left, core.sim_t
        elif core.sim_t - self.best_t > 15.0:
            return 0.0, 0.0, f"failed: blocked, no progress for 15 s, {left:.2f} m from the goal"
        if core.sim_t >= self.next_progress:
            self.next_progress += self.PROGRESS_S
            core.queue("goal_progress", f"{left:.2f} m to go", remaining_m=round(left, 3),
                       goal=list(self.goal))
        due = core.sim_t - max(self.last_plan, self.last_check) >= self.REPLAN_S
        if due and self.path is not None:
            self.last_check = core.sim_t
        if self.path is None or (due and (core.guard_blocking or core.grid.path_blocked(self.path))):
            if self.path is None and not due:  # no path yet: retry at the replan rate
                return 0.0, 0.0, None
            self._replan(core)
            if self.path is None:
                if core.sim_t - self.no_path_since > 3.0:
                    return 0.0, 0.0, "failed: no path to the goal in the occupancy grid"
                return 0.0, 0.0, None
        return self._follow(core, left)

    def _follow(self, core, left: float):
        x, y = core.odom.x, core.odom.y
        while len(self.path) > 1 and math.hypot(self.path[0][0] - x, self.path[0][1] - y) < self.PASSED:
            self.path.pop(0)
        target = self.path[-1]
        for px, py in self.path:
            if math.hypot(px - x, py - y) >= self.LOOKAHEAD:
                target = (px, py)
                break
        err = wrap(math.atan2(target[1] - y, target[0] - x) - core.odom.yaw)
        w = max(-1.5, min(1.5, 2.5 * err))
        if abs(err) > 0.6:
            return 0.0, w, None
        v = self.speed * math.cos(err) * min(1.0, 0.3 + left / 0.6)
        return v, w, None


class Straight:
    """Drive ``distance`` along the current heading; when something blocks the way,
    go around it to the same end point with the planner (seed 000 §IV-C:
    "navigate straight ahead, avoiding obstacles")."""

    def __init__(self, name: str, core, distance: float, speed: float):
        self.name = name
        self.x0, self.y0, self.yaw0 = core.odom.x, core.odom.y, core.odom.yaw
        self.distance, self.speed = distance, speed
        self.end = (self.x0 + distance * math.cos(self.yaw0), self.y0 + distance * math.sin(self.yaw0))
        self.detour: Navigate | None = None

    def step(self, core):
        if self.detour is not None:
            return self.detour.step(core)
        dx, dy = core.odom.x - self.x0, core.odom.y - self.y0
        along = dx * math.cos(self.yaw0) + dy * math.sin(self.yaw0)
        cross = -dx * math.sin(self.yaw0) + dy * math.cos(self.yaw0)
        if along >= self.distance - 0.01:
            return 0.0, 0.0, "done"
        if core.guard_blocking:
            self.detour = Navigate(self.name, core, self.end, 0.1, 60.0, self.speed)
            return self.detour.step(core)
        w = HEADING_GAIN * wrap(self.yaw0 - core.odom.yaw) - CROSS_GAIN * cross
        v = self.speed * min(1.0, 0.25 + (self.distance - along) / 0.3)
        return v, max(-1.0, min(1.0, w)), None
