"""`sleevelink bench <what>`: benchmarks that print numbers and write JSON."""

from __future__ import annotations

import argparse
import importlib

BENCHES = {
    "edge": ("sleeve_edge.bench", "main", "per-window latency and real-time factor of the sleeve pipeline"),
    "robots": ("robot_agents.bench", "main", "real-time factor and CPU share of each robot world"),
    "recorder": ("fleet.bench", "main_recorder", "recorder throughput against the bare MCAP writer"),
    "fleet": ("sleevelink.bench_fleet", "main", "8 sleeves and 12 robots: latency, loss, memory"),
    "arm-control": ("robot_agents.arm_control_bench", "main",
                    "position against sliding-mode arm control: tracking error and chattering"),
    "codec": ("sleevelink.bench_codec", "main", "encode / decode time per message type beside plain msgpack"),
}


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="sleevelink bench", description=__doc__.splitlines()[0])
    p.add_argument("what", choices=sorted(BENCHES), help="; ".join(f"{k}: {v[2]}" for k, v in BENCHES.items()))
    args = p.parse_args(argv[:1])
    module, func, _ = BENCHES[args.what]
    return int(getattr(importlib.import_module(module), func)(argv[1:]) or 0)
