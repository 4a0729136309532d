"""A bare Zenoh relay: republish every sample of one key on another, untouched.

The demo chains relays to measure a bare multi-hop Zenoh delivery time in the
same run as the system's own decision-to-actuation latency, so the two figures
share the machine's load and can be compared as a ratio. It sends with the
robot commands' quality of service (protocol/qos.py), the path it stands beside.
"""

from __future__ import annotations

import argparse
import os
import signal
import threading

import zenoh

from protocol.qos import QOS
from runtime.agent import zenoh_qos
from runtime.session import ZenohSettings, add_zenoh_args

CLOSE_LIMIT_S = 1.5


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sleevelink.relay", description=__doc__.splitlines()[0])
    p.add_argument("--id", required=True)
    p.add_argument("--from-key", required=True)
    p.add_argument("--to-key", required=True)
    add_zenoh_args(p)
    args = p.parse_args(argv)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    with ZenohSettings.from_args(args).open() as session:
        pub = session.declare_publisher(args.to_key, **zenoh_qos(QOS["robot_cmd"]))

        def relay(sample: zenoh.Sample) -> None:
            if not stop.is_set():
                pub.put(sample.payload)

        sub = session.declare_subscriber(args.from_key, relay)
        while not stop.wait(0.2):  # a timed wait lets the signal handler run promptly
            pass
        # A relay holds no data, so its shutdown must never outlast the launcher's grace period:
        # if closing the session stalls in a busy mesh, leave without it.
        watchdog = threading.Timer(CLOSE_LIMIT_S, os._exit, args=(0,))
        watchdog.daemon = True
        watchdog.start()
        # the subscriber first: a callback still putting while the session closes can stall the close
        sub.undeclare()
        pub.undeclare()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
