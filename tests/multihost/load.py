"""The fleet bench (protocol/bench_fleet.py) across network namespaces: one host per agent.

    sudo .venv/bin/python tests/multihost/load.py [--sleeves 8] [--robots 12] [--seconds 60] [--json FILE]

Hosts: the router, a station (recorder and the interpreters), one host per
sleeve and one per robot, all on one bridge; every agent is a client of the
embedded router. Prints the same figures as `sleevelink bench fleet`.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from deployment import render  # noqa: E402
from netns import Network, Proc, have_netns, sweep_stale  # noqa: E402

from sleevelink import bench_fleet  # noqa: E402

ROUTER_PORT = 7447


class NetHandle:
    def __init__(self, proc: Proc):
        self.proc = proc

    def wait(self, timeout: float) -> int:
        try:
            return self.proc.popen.wait(timeout=timeout)
        except Exception:
            self.proc.kill9()
            return self.proc.popen.wait()

    def output(self) -> str:
        return self.proc.output()


def host_of(a: bench_fleet.AgentPlan) -> str:
    return "station" if a.role in ("recorder", "interpreter") else a.id


def run(sleeves: int, robots: int, seconds: float, baseline_s: float, startup_s: float, logdir: Path) -> dict:
    with Network(tag=f"ld{os.getpid() % 10000}", logdir=logdir) as net:
        for h in ["router", "station", *[f"s{i}" for i in range(sleeves)], *[f"r{j}" for j in range(robots)]]:
            net.add_host(h)
        # the deployment's own configs (deploy/render.py), plain TCP
        m = {"namespace": "sleevelink", "hosts": {"router": net.addr("router")},
             "router": {"host": "router", "port": ROUTER_PORT, "id": "router", "kind": "embedded"}}
        router_conf, client_conf = logdir / "router.json5", logdir / "client.json5"
        router_conf.write_text(json.dumps(render.router_config(m)))
        client_conf.write_text(json.dumps(render.client_config(m, "bench")))
        router = net.start("router", "router", [sys.executable, "-m", "sleevelink.cli", "router",
                                                "--zenoh-config", str(router_conf),
                                                *sum((["--listen", e] for e in render.router_listen(m)), [])])
        zargs = ["--zenoh-config", str(client_conf)]
        figures = {}
        for name, s, r, secs in bench_fleet.phases(sleeves, robots, seconds, baseline_s):
            print(f"load: {name}: {s} sleeve(s), {r} robot(s), {secs:.0f} s across namespaces", file=sys.stderr)
            figures[name] = bench_fleet.run_phase(
                lambda a, argv, n=name: NetHandle(net.start(host_of(a), f"{n}-{a.id}", argv)),
                lambda a: zargs, s, r, secs, startup_s)
        assert router.alive(), router.output()[-2000:]
    return {**figures, "verdict": bench_fleet.compare(figures),
            "router": "embedded, separate namespace"}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="tests/multihost/load.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--sleeves", type=int, default=8)
    p.add_argument("--robots", type=int, default=12)
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--baseline-seconds", type=float, default=20.0)
    p.add_argument("--startup", type=float, default=15.0)
    p.add_argument("--json", metavar="FILE")
    args = p.parse_args(argv)
    reason = have_netns()
    if reason:
        print(f"load: {reason}", file=sys.stderr)
        return 2
    sweep_stale()
    result = run(args.sleeves, args.robots, args.seconds, args.baseline_seconds, args.startup,
                 Path(tempfile.mkdtemp(prefix="sleevelink-load-")))
    print(bench_fleet.report(result))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
