"""The Zenoh shell every robot shares: one process, one world, one core.

``sleevelink robot <kind> --id ID [--world FILE] [--realtime-factor F]
[--deadman-ms N] [--state-hz H]`` plus the kind's own flags. The shell

- loads the world file into a PyBullet DIRECT client and builds the kind's core
  (robot_agents/registry.py);
- steps the core's control loop at 240 Hz paced to real time, or F times
  faster (``--realtime-factor 0``: flat out), catching up after a stall with
  bounded sub-steps and never a backlog (PhysicsLoop), on a thread
  ``--physics-nice`` levels (default 10) below the command callbacks: on a busy
  host physics and telemetry give way, commands and e-stops do not;
- subscribes to ``robot/<id>/cmd`` and APPLIES each command inside the
  subscriber callback under the agent lock (interfaces.md, LATENCY), ahead of
  the physics loop's next step, stamping applied_t_ns with the wall clock once
  the targets are set;
- subscribes to ``estop`` and to ``robot/*/state`` (other robots' poses, which
  a core may mirror into its own world, e.g. rovers as kinematic bodies);
- publishes ``state`` (``--state-hz``, default 30), ``event`` and
  ``perception``, and answers status JSON with the core's kind, its
  capabilities (every command it accepts, protocol/capabilities.py), mode,
  pose, guard, deadman, e-stop, counters and latency percentiles.

The kind's own flags come from its ``Params`` dataclass (robot_agents/params.py).
"""

from __future__ import annotations

import argparse
import logging
import sys
import threading
import time

from protocol.messages import Estop, RobotCommand, RobotState
from runtime.agent import lower_thread_priority
from runtime.service import open_agent, service_parser

from .base import RobotCore
from .lease import DEFAULT_LEASE_MS, Lease
from .params import add_params, params_from_args
from .registry import core_class
from .world import World, WorldError

LOGGED_EVENTS = {"lease_taken_over": logging.WARNING, "lease_granted": logging.INFO,
                 "lease_released": logging.INFO, "lease_expired": logging.INFO}
PEER_TIMEOUT_S = 2.0          # a peer silent this long is no longer mirrored
SWITCH_INTERVAL_S = 0.0005    # hand the GIL to a command callback quickly (LATENCY)
MAX_CATCHUP_STEPS = 4         # steps run back to back after a stall; an older backlog is dropped
PHYSICS_NICE = 10             # on a busy host physics and telemetry give way to commands and e-stops


def build_parser(kind: str) -> argparse.ArgumentParser:
    cls = core_class(kind)
    p = service_parser(f"sleevelink robot {kind}", f"run a {kind} robot agent in its own PyBullet world")
    p.add_argument("--world", default=cls.default_world, metavar="FILE",
                   help=f"world file, or a name in robot_agents/worlds/ (default {cls.default_world})")
    p.add_argument("--realtime-factor", type=float, default=1.0, metavar="F",
                   help="simulated seconds per wall second (default 1; 0 = as fast as possible)")
    p.add_argument("--state-hz", type=float, default=30.0, metavar="H", help="state publish rate (>= 20)")
    p.add_argument("--physics-nice", type=int, default=PHYSICS_NICE, choices=range(0, 20), metavar="N",
                   help=f"the physics loop's and telemetry timers' threads run N nice levels below the "
                        f"command callbacks (default {PHYSICS_NICE}; 0-19)")
    p.add_argument("--lease-ms", type=float, default=DEFAULT_LEASE_MS, metavar="N",
                   help=f"one operator at a time: a lease expires after N ms without a command from its "
                        f"holder (default {DEFAULT_LEASE_MS:g}; 0 = no leases)")
    add_params(p, cls.Params, kind)
    return p


def build_core(kind: str, args: argparse.Namespace, world: World | None = None) -> RobotCore:
    """The world file loaded (unless given) and the kind's core built from parsed arguments."""
    if args.realtime_factor < 0:
        raise WorldError(f"--realtime-factor: {args.realtime_factor} must be >= 0")
    if args.lease_ms < 0:
        raise WorldError(f"--lease-ms: {args.lease_ms} must be >= 0")
    cls = core_class(kind)
    params = params_from_args(cls.Params, args)   # ValueError names the flag
    core = cls(args.id, world if world is not None else World.load(args.world), params)
    core.lease = Lease(args.lease_ms)
    return core


class PhysicsLoop(threading.Thread):
    """Steps the core at 240 Hz x factor on its own thread.

    The control path goes first (docs/ARCHITECTURE.md, "Quality of service"): the loop
    takes the agent lock one step at a time and, before each step, lets a command or
    e-stop callback that is waiting for the lock go ahead, so a command waits for at
    most the one step in progress. When the host falls behind (busy, or a step took
    long) the loop catches up with at most MAX_CATCHUP_STEPS steps back to back and
    drops the rest of the backlog (counted in ``physics_steps_dropped``): the world
    then runs slower than real time for a moment instead of ever queueing steps.
    """

    def __init__(self, agent, core: RobotCore, factor: float, publish_events, nice: int = PHYSICS_NICE):
        super().__init__(name=f"{core.id}-physics", daemon=True)
        self.agent, self.core, self.factor, self.nice = agent, core, factor, nice
        self.publish_events = publish_events
        self.wall_start = 0.0
        self.sim_steps = 0
        self.dropped_steps = 0

    def achieved_factor(self) -> float:
        wall = time.perf_counter() - self.wall_start
        return round(self.sim_steps * self.core.dt / wall, 3) if wall > 0 else 0.0

    def step(self) -> None:
        self.agent.yield_to_urgent()
        self.agent.guarded(self._control_step, what="physics")  # a bug in one step must not stop the loop
        self.sim_steps += 1

    def _control_step(self) -> None:
        self.publish_events(self.core.control_step(time.time_ns()))

    def run(self) -> None:
        lower_thread_priority(self.nice)
        period = self.core.dt / self.factor if self.factor > 0 else 0.0
        self.wall_start = nxt = time.perf_counter()
        while not self.agent.stopping:
            self.step()
            if period == 0.0:
                continue
            nxt += period
            delay = nxt - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            elif delay < -MAX_CATCHUP_STEPS * period:  # behind by more than the catch-up bound
                self.dropped_steps += int(-delay / period) - MAX_CATCHUP_STEPS
                nxt = time.perf_counter() - MAX_CATCHUP_STEPS * period


class RobotShell:
    def __init__(self, agent, core: RobotCore, args: argparse.Namespace):
        self.agent, self.core, self.args = agent, core, args
        k = agent.keys
        self.pub_state = agent.publisher(k.robot_state(core.id))
        self.pub_event = agent.publisher(k.robot_event(core.id))
        self.pub_perception = agent.publisher(k.robot_perception(core.id))
        self.loop = PhysicsLoop(agent, core, args.realtime_factor, self.publish_events, args.physics_nice)
        self.peer_seen: dict[str, float] = {}

    def publish_events(self, events) -> None:
        for e in events:
            self.pub_event.put(e)
            if e.event in LOGGED_EVENTS:  # who commands the robot is in its log, take-overs loudest
                self.agent.log.log(LOGGED_EVENTS[e.event], "%s: %s", e.event, e.detail)

    def on_cmd(self, msg: RobotCommand, _key: str) -> None:
        self.publish_events(self.core.handle(msg, time.time_ns(), clock=time.time_ns))

    def on_estop(self, msg: Estop, _key: str) -> None:
        self.publish_events(self.core.estop(msg, time.time_ns()))

    def on_peer_state(self, msg: RobotState, key: str) -> None:
        peer = self.agent.keys.parse(key).id
        if peer != self.core.id:
            self.peer_seen[peer] = time.monotonic()
            self.core.set_peer(peer, msg.kind, msg.pose)

    def drop_silent_peers(self) -> None:
        now = time.monotonic()
        for peer in [p for p, t in self.peer_seen.items() if now - t > PEER_TIMEOUT_S]:
            del self.peer_seen[peer]
            self.core.drop_peer(peer)

    def publish_state(self) -> None:
        self.pub_state.put(self.core.state(time.time_ns()))

    def publish_perception(self) -> None:
        self.drop_silent_peers()
        msg = self.core.perception(time.time_ns())
        if msg is not None:
            self.pub_perception.put(msg)

    def status(self) -> dict:
        return {**self.core.status(), "world": self.args.world,
                "realtime_factor_target": self.args.realtime_factor,
                "realtime_factor_achieved": self.loop.achieved_factor(),
                "physics_steps_dropped": self.loop.dropped_steps}

    def start(self) -> None:
        a, k = self.agent, self.agent.keys
        a.subscribe(k.robot_cmd(self.core.id), RobotCommand, self.on_cmd, urgent=True)
        a.subscribe(k.estop(), Estop, self.on_estop, urgent=True)
        if self.core.mirrors_peers:  # every robot's state at 30 Hz: only for a core that uses it
            a.subscribe(k.all_robot_states(), RobotState, self.on_peer_state)
        a.status_extra = self.status
        nice = self.args.physics_nice
        a.every(1.0 / max(20.0, self.args.state_hz), self.publish_state, name="state", nice=nice)
        a.every(0.5, self.publish_perception, name="perception", nice=nice)
        self.loop.start()
        a.state = "running"


def run(kind: str, argv: list[str]) -> int:
    args = build_parser(kind).parse_args(argv)
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    try:
        core = build_core(kind, args)
    except (WorldError, ValueError) as e:
        print(f"sleevelink robot {kind}: {e}", file=sys.stderr)
        return 2
    agent = open_agent("robot", args)
    RobotShell(agent, core, args).start()
    return agent.run_forever()
