"""Small tools for the multi-host harness, built on the protocol package.

    python tests/multihost/agents.py driver --id drv-1 --robots rover-1,rover-2 [--rate 40]
    python tests/multihost/agents.py inject --id intruder --robot rover-1 [--estop] [--count 50]
    python tests/multihost/agents.py watch  --id station --robot rover-1 [--seconds 10]

``driver`` stands in for an interpreter holding a drive gesture: one VJ drive
per robot every 1/rate s, an agent with a status like any other. ``inject`` is an
intruder's bare session putting well-formed commands (or an e-stop); ``watch``
logs a robot's state stream and its events as JSON lines, to time stops and restarts.
"""

from __future__ import annotations

import json
import sys
import time

from protocol.keys import Keys
from protocol.messages import Estop, RobotCommand, RobotEvent, RobotState, decode, encode
from protocol.schema import ProtocolError
from runtime.agent import now_ns
from runtime.service import open_agent, service_parser
from runtime.session import ZenohSettings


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
    """Print one JSON line per RobotState (receive time, speed) and RobotEvent of a robot for a while."""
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

    def on_event(sample) -> None:
        try:
            ev = decode(sample.payload.to_bytes(), RobotEvent)
        except ProtocolError:
            return
        print(json.dumps({"recv_ns": now_ns(), "t_ns": ev.t_ns, "event": ev.event, "data": ev.data},
                         default=str), flush=True)

    subs = [session.declare_subscriber(keys.robot_state(args.robot), on_state),
            session.declare_subscriber(keys.robot_event(args.robot), on_event)]
    time.sleep(args.seconds)
    for sub in subs:
        sub.undeclare()
    session.close()
    return 0


def main(argv: list[str]) -> int:
    roles = {"driver": run_driver, "inject": run_inject, "watch": run_watch}
    if not argv or argv[0] not in roles:
        print(f"usage: agents.py {{{'|'.join(roles)}}} --id ID [options]", file=sys.stderr)
        return 2
    return roles[argv[0]](argv[1:])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
