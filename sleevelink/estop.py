"""`sleevelink estop [--clear]`: engage (or clear) the fleet-wide emergency stop."""

from __future__ import annotations

import argparse
import time

from protocol.keys import Keys
from protocol.messages import Estop, encode
from protocol.qos import QOS
from runtime.agent import zenoh_qos
from runtime.session import ZenohSettings, add_zenoh_args

from .status import DEFAULT_CONNECT


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="sleevelink estop", description=__doc__.splitlines()[0])
    add_zenoh_args(p)
    p.add_argument("--clear", action="store_true", help="clear a latched e-stop")
    p.add_argument("--reason", default="operator")
    p.add_argument("--source", default="cli")
    args = p.parse_args(argv)
    args.connect = args.connect or [DEFAULT_CONNECT]
    args.mode = args.mode or "client"
    keys = Keys(args.namespace)
    with ZenohSettings.from_args(args).open() as session:
        msg = Estop(seq=1, t_ns=time.time_ns(), engaged=not args.clear, source=args.source,
                    reason=args.reason)
        session.put(keys.estop(), encode(msg), **zenoh_qos(QOS["estop"]))
        time.sleep(0.2)  # let the put leave before the session closes
    print(f"e-stop {'cleared' if args.clear else 'engaged'} on {keys.estop()}")
    return 0
