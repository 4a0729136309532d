"""Driving a rover core with a synthetic clock, as the shell would with real time."""

from __future__ import annotations

import itertools

from protocol.messages import RobotCommand
from robot_agents.rover import RoverCore, RoverParams
from robot_agents.world import World

T0 = 1_000_000_000_000_000_000  # an arbitrary epoch, ns
_seq = itertools.count(1)


def rover(rid: str = "test", start=None, world: str = "field.yaml", **kw) -> RoverCore:
    core = RoverCore(rid, World.load(world), RoverParams(start=start, **kw))
    core.now_ns = T0
    return core


def send(core, ctype: str, name: str, **args) -> list:
    cmd = RobotCommand(t_ns=core.now_ns, seq=next(_seq), ctype=ctype, name=name, args=args,
                       source="test", ttl_ms=500, decision_t_ns=core.now_ns)
    return core.handle(cmd, core.now_ns)


def hold_vj(core, linear: float, seconds: float, angular: float = 0.0, every_s: float = 0.05,
            watch=None, **args) -> list:
    """VJ drive repeated every 50 ms (a held gesture); watch(core) is called after each step."""
    events = []
    for _ in range(int(round(seconds / every_s))):
        events += send(core, "VJ", "drive", linear=linear, angular=angular, **args)
        for _ in range(int(round(every_s / core.dt))):
            events += core.control_step(core.now_ns + int(round(core.dt * 1e9)))
            if watch is not None:
                watch(core)
    return events


def run_until(core, names: tuple, seconds: float, watch=None) -> list:
    """Step until one of the event names appears (or seconds of simulated time pass)."""
    events = []
    for _ in range(int(seconds / core.dt)):
        events += core.control_step(core.now_ns + int(round(core.dt * 1e9)))
        if watch is not None:
            watch(core)
        if any(e.event in names for e in events):
            break
    return events


def contacts(core, body_name: str) -> int:
    return len(core.p.getContactPoints(core.body, core.world.body[body_name]))


def clearance(core, body_name: str) -> float:
    pts = core.p.getClosestPoints(core.body, core.world.body[body_name], 5.0)
    return min(p[8] for p in pts)


def wheel_speed(core) -> float:
    """Rim speed of the wheels now (m/s), from the joint states."""
    js = core.p.getJointStates(core.body, core.wheels)
    return 0.06 * (js[0][1] + js[1][1]) / 2


def body_speed(core) -> float:
    vx, vy, _ = core.p.getBaseVelocity(core.body)[0]
    return (vx * vx + vy * vy) ** 0.5
