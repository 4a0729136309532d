"""A minimal agent for foundation tests: counts robot commands and republishes them as events.

It stands in for a real service until one exists; it uses the same runtime.
"""

import sys

from protocol.messages import RobotCommand, RobotEvent
from runtime.service import open_agent, service_parser


def main(argv):
    p = service_parser("echo-agent", "test agent", default_id="echo")
    p.add_argument("--crash-after", type=float, default=0.0, help="exit 3 after this many seconds")
    args = p.parse_args(argv)
    agent = open_agent("test", args)
    received = []
    pub = agent.publisher(agent.keys.robot_event(agent.id))

    def on_cmd(msg: RobotCommand, key: str) -> None:
        received.append(msg.seq)
        pub.put(RobotEvent(t_ns=msg.t_ns, event="procedure_done", detail=f"echo {msg.name}"))

    agent.subscribe(agent.keys.robot_cmd(agent.id), RobotCommand, on_cmd)
    agent.status_extra = lambda: {"commands_received": len(received), "mode": "echo"}
    agent.state = "running"
    if args.crash_after:
        if agent.wait(args.crash_after):
            agent.close()
            return 0
        agent.close()
        return 3
    return agent.run_forever()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
