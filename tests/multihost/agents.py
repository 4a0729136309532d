"""Small agents for the multi-host harness, built on protocol.runtime.Agent.

    python tests/multihost/agents.py robot  --id rover-1 [--deadman 0.3] [zenoh flags]
    python tests/multihost/agents.py driver --id drv-1 --robots rover-1,rover-2 [--rate 40]
    python tests/multihost/agents.py inject --id intruder --robot rover-1 [--estop] [--count 50]
    python tests/multihost/agents.py watch  --id station --robot rover-1 [--seconds 10]

``robot`` applies VJ drive commands inside its subscriber callback (after the
stale and sequence checks of the shared interface), stops by itself when no
fresh command came for ``deadman`` seconds, latches on e-stop, integrates its
pose at 50 Hz and publishes RobotState. ``driver`` stands in for an
interpreter holding a drive gesture: one VJ drive per robot every 1/rate s.
Both answer status like every agent, so the harness reads them with
`sleevelink status` or zenoh-cli exactly as it reads the real services.
"""

from __future__ import annotations

import json
import math
import sys
import time

import numpy as np

from protocol.keys import Keys
from protocol.messages import Estop, RobotCommand, RobotState, decode, encode
from protocol.schema import ProtocolError
from protocol.runtime import now_ns
from protocol.service import open_agent, service_parser
from protocol.session import ZenohSettings


class DriveCore:
    """Velocity from VJ commands, deadman, e-stop latch and pose integration."""

    def __init__(self, deadman_s: float):
        self.deadman_s = deadman_s
        self.linear = 0.0
        self.angular = 0.0
        self.pose = [0.0, 0.0, 0.0]  # x, y, yaw
        self.last_cmd_ns = 0
        self.last_seq: dict[str, tuple[int, int]] = {}  # source -> (seq, t_ns)
        self.estop = False
        self.applied = 0
        self.stale = 0
        self.out_of_order = 0
        self.deadman_stops = 0
        self.latency_ms: list[float] = []
        self.applied_decision_t_ns = 0
        self.applied_t_ns = 0
        self.distance = 0.0

    def command(self, cmd: RobotCommand, t_ns: int) -> None:
        if cmd.t_ns + cmd.ttl_ms * 1_000_000 < t_ns:
            self.stale += 1
            return
        last_seq, last_t = self.last_seq.get(cmd.source, (0, 0))
        # a seq that went back with a stamp a second newer is a restarted publisher, not a reorder
        if cmd.seq <= last_seq and cmd.t_ns < last_t + 1_000_000_000:
            self.out_of_order += 1
            return
        self.last_seq[cmd.source] = (cmd.seq, cmd.t_ns)
        if self.estop:
            return
        if cmd.ctype == "VJ" and cmd.name == "drive":
            self.linear = float(cmd.args.get("linear", 0.0))
            self.angular = float(cmd.args.get("angular", 0.0))
        else:
            self.linear = self.angular = 0.0
        self.last_cmd_ns = t_ns
        self.applied += 1
        self.applied_decision_t_ns = cmd.decision_t_ns
        self.applied_t_ns = t_ns
        if cmd.decision_t_ns:
            self.latency_ms.append((t_ns - cmd.decision_t_ns) / 1e6)
            del self.latency_ms[:-5000]

    def set_estop(self, engaged: bool) -> None:
        self.estop = engaged
        if engaged:
            self.linear = self.angular = 0.0

    @property
    def moving(self) -> bool:
        return self.linear != 0.0 or self.angular != 0.0

    def tick(self, t_ns: int, dt: float) -> None:
        if self.moving and t_ns - self.last_cmd_ns > self.deadman_s * 1e9:
            self.linear = self.angular = 0.0
            self.deadman_stops += 1
        x, y, yaw = self.pose
        self.pose = [x + self.linear * math.cos(yaw) * dt, y + self.linear * math.sin(yaw) * dt,
                     yaw + self.angular * dt]
        self.distance += abs(self.linear) * dt

    def latency(self) -> dict[str, float]:
        if not self.latency_ms:
            return {}
        a = np.asarray(self.latency_ms)
        return {"p50": round(float(np.percentile(a, 50)), 3), "p99": round(float(np.percentile(a, 99)), 3),
                "n": int(a.size)}


def run_robot(argv: list[str]) -> int:
    p = service_parser("agents.py robot", "test rover: VJ drive with deadman")
    p.add_argument("--deadman", type=float, default=0.3)
    args = p.parse_args(argv)
    agent = open_agent("robot", args)
    core = DriveCore(args.deadman)
    state_pub = agent.publisher(agent.keys.robot_state(args.id))
    agent.subscribe(agent.keys.robot_cmd(args.id), RobotCommand, lambda m, k: core.command(m, now_ns()))
    agent.subscribe(agent.keys.estop(), Estop, lambda m, k: core.set_estop(m.engaged))

    def tick() -> None:
        core.tick(now_ns(), 0.02)
        state_pub.put(RobotState(t_ns=now_ns(), kind="rover",
                                 mode="driving" if core.moving else "idle",
                                 pose=(core.pose[0], core.pose[1], 0.0, 0.0, 0.0, core.pose[2]),
                                 velocity=(core.linear, core.angular), estop=core.estop,
                                 applied_decision_t_ns=core.applied_decision_t_ns,
                                 applied_t_ns=core.applied_t_ns))

    agent.every(0.02, tick, name="physics")
    agent.status_extra = lambda: {
        "moving": core.moving, "velocity": [core.linear, core.angular], "pose": core.pose,
        "distance": round(core.distance, 4), "applied": core.applied, "stale": core.stale,
        "out_of_order": core.out_of_order, "deadman_stops": core.deadman_stops, "estop": core.estop,
        "latency_ms": core.latency(),
    }
    return agent.run_forever()


def run_driver(argv: list[str]) -> int:
    p = service_parser("agents.py driver", "test interpreter: holds VJ drive for every robot")
    p.add_argument("--robots", required=True, help="comma-separated robot ids")
    p.add_argument("--rate", type=float, default=40.0, help="commands per second per robot")
    p.add_argument("--linear", type=float, default=0.0, help="m/s")
    p.add_argument("--angular", type=float, default=0.8, help="rad/s (turning on the spot keeps clear of obstacles)")
    args = p.parse_args(argv)
    agent = open_agent("interpreter", args)
    robots = [r for r in args.robots.split(",") if r]
    pubs = {r: agent.publisher(agent.keys.robot_cmd(r)) for r in robots}

    def send() -> None:
        t = now_ns()
        for pub in pubs.values():
            pub.put(RobotCommand(t_ns=t, ctype="VJ", name="drive",
                                 args={"linear": args.linear, "angular": args.angular},
                                 ttl_ms=300, source=args.id, decision_t_ns=t))

    agent.every(1.0 / args.rate, send, name="drive")
    agent.status_extra = lambda: {"robots": robots, "rate": args.rate}
    return agent.run_forever()


def run_inject(argv: list[str]) -> int:
    """Put well-formed drive commands (or an e-stop) from a bare session: an intruder's view."""
    p = service_parser("agents.py inject", "put commands on a robot's key or the e-stop")
    p.add_argument("--robot", help="robot id whose cmd key to put on")
    p.add_argument("--estop", action="store_true", help="put an engaged e-stop instead")
    p.add_argument("--count", type=int, default=50)
    p.add_argument("--period", type=float, default=0.02)
    args = p.parse_args(argv)
    keys = Keys(args.namespace)
    session = ZenohSettings.from_args(args).open()
    for seq in range(1, args.count + 1):
        t = now_ns()
        if args.estop:
            key, msg = keys.estop(), Estop(seq=seq, t_ns=t, engaged=True, source=args.id)
        else:
            key = keys.robot_cmd(args.robot)
            msg = RobotCommand(seq=seq, t_ns=t, ctype="VJ", name="drive", args={"linear": 1.0, "angular": 0.0},
                               ttl_ms=300, source=args.id, decision_t_ns=t)
        session.put(key, encode(msg))
        time.sleep(args.period)
    session.close()
    print(f"put {args.count} on {key}")
    return 0


def run_watch(argv: list[str]) -> int:
    """Print one JSON line per RobotState of a robot (receive time, speed) for a while."""
    p = service_parser("agents.py watch", "log a robot's state stream")
    p.add_argument("--robot", required=True)
    p.add_argument("--seconds", type=float, default=10.0)
    args = p.parse_args(argv)
    keys = Keys(args.namespace)
    session = ZenohSettings.from_args(args).open()

    def on_state(sample) -> None:
        try:
            st = decode(sample.payload.to_bytes(), RobotState)
        except ProtocolError:
            return
        print(json.dumps({"recv_ns": now_ns(), "t_ns": st.t_ns, "linear": st.velocity[0],
                          "angular": st.velocity[1], "estop": st.estop}), flush=True)

    sub = session.declare_subscriber(keys.robot_state(args.robot), on_state)
    time.sleep(args.seconds)
    sub.undeclare()
    session.close()
    return 0


def main(argv: list[str]) -> int:
    roles = {"robot": run_robot, "driver": run_driver, "inject": run_inject, "watch": run_watch}
    if not argv or argv[0] not in roles:
        print(f"usage: agents.py {{{'|'.join(roles)}}} --id ID [options]", file=sys.stderr)
        return 2
    return roles[argv[0]](argv[1:])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
