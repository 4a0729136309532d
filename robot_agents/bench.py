"""`sleevelink bench robots [--json OUT]`: each robot kind's world at 240 Hz.

For every kind in the registry (robot_agents/registry.py):
- ``realtime_factor``: the pure core stepped flat out in this process, simulated
  seconds per wall second (``realtime_factor_cpu``: per CPU second of the
  stepping thread, which other load on a shared host does not change);
- ``bare_realtime_factor``: the same world with the same bodies (the core built,
  then left alone) stepped by ``stepSimulation`` alone, no agent logic; and
  ``overhead_ratio``: bare over the core per CPU second, what the robot's own
  control, guards and bookkeeping cost on top of the physics (1 = nothing);
- ``cpu_share``: the real agent (`sleevelink robot <kind>`, its own process with
  its Zenoh session, state publishing and status) paced at real time; its CPU
  time (user + system, from /proc) over wall time, as a share of one core.
Both runs first send the kind's ``bench_commands`` so the robot is working
(the rover navigates to a goal). Numbers go to stdout and, with --json, to a
file under the key ``robots``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

from tqdm import tqdm

from protocol.keys import Keys
from protocol.messages import RobotCommand, encode
from runtime.children import stop
from runtime.json_file import json_out, write_json
from runtime.session import ZenohSettings, free_port, loopback
from runtime.stats import cpu_seconds

from .registry import core_class
from .registry import kinds as known_kinds
from .shell import build_core, build_parser
from .world import World

T0 = 1_000_000_000_000_000_000
CONNECT_TIMEOUT_S = 120.0  # an agent starts slowly on a busy host


def _commands(kind_cls, t_ns: int) -> list[RobotCommand]:
    return [RobotCommand(seq=i + 1, t_ns=t_ns, ctype=c, name=n, args=dict(a), source="bench",
                         ttl_ms=600_000, decision_t_ns=t_ns)
            for i, (c, n, a) in enumerate(kind_cls.bench_commands)]


def _built(kind: str, rid: str):
    args = build_parser(kind).parse_args(["--id", rid])
    world = World.load(args.world)
    core = build_core(kind, args, world)
    core.now_ns = T0
    for cmd in _commands(type(core), T0):
        core.handle(cmd, T0)
    return world, core


def flat_out(kind: str, rid: str, seconds: float) -> tuple[float, float]:
    """Simulated seconds per wall second, and per CPU second of this thread, the core
    alone as fast as it goes (on a shared host the first also counts others' load)."""
    world, core = _built(kind, rid)
    step_ns = int(round(core.dt * 1e9))
    n = int(round(seconds / core.dt))
    t, start, cpu = T0, time.perf_counter(), time.thread_time()
    try:
        for _ in range(n):
            t += step_ns
            core.control_step(t)
    finally:
        world.close()
    sim = n * core.dt
    return sim / (time.perf_counter() - start), sim / (time.thread_time() - cpu)


def bare(kind: str, rid: str, seconds: float) -> tuple[float, float]:
    """The same as flat_out for the same world and bodies stepped with no agent logic."""
    world, core = _built(kind, rid)
    n = int(round(seconds / core.dt))
    start, cpu = time.perf_counter(), time.thread_time()
    try:
        for _ in range(n):
            world.p.stepSimulation()
    finally:
        world.close()
    sim = n * core.dt
    return sim / (time.perf_counter() - start), sim / (time.thread_time() - cpu)


def paced(kind: str, rid: str, seconds: float, warmup: float) -> dict:
    """The real agent at real time: CPU share of one core over ``seconds`` after ``warmup``."""
    port = free_port()
    argv = [sys.executable, "-m", "robot_agents.cli", kind, "--id", rid,
            "--listen", loopback(port), "--log-level", "WARNING"]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        session = _connect(port, proc, rid)
        try:
            keys = Keys()
            for cmd in _commands(core_class(kind), time.time_ns()):
                session.put(keys.robot_cmd(rid), encode(cmd))
            time.sleep(warmup)
            cpu0, wall0 = cpu_seconds(proc.pid), time.monotonic()
            time.sleep(seconds)
            cpu, wall = cpu_seconds(proc.pid) - cpu0, time.monotonic() - wall0
            status = _status(session, keys, rid)
        finally:
            session.close()
    finally:
        stop(proc)
    return {"cpu_share": cpu / wall, "paced_realtime_factor": status.get("realtime_factor_achieved"),
            "mode": status.get("mode")}


def _connect(port: int, proc: subprocess.Popen, rid: str):
    settings = ZenohSettings(mode="peer", connect=[loopback(port)])
    deadline = time.monotonic() + CONNECT_TIMEOUT_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"the agent exited: {proc.stderr.read().decode()[-500:]}")
        try:
            s = settings.open()
        except Exception:
            time.sleep(0.2)
            continue
        if _status(s, Keys(), rid, probe=True):
            return s
        s.close()
        time.sleep(0.2)
    raise RuntimeError(f"the agent on port {port} did not come up in {CONNECT_TIMEOUT_S:.0f} s")


def _status(session, keys: Keys, rid: str, probe: bool = False) -> dict:
    for _ in range(1 if probe else 10):
        for r in session.get(keys.status("robot", rid), timeout=1.0):
            if r.ok is not None:
                return json.loads(r.ok.payload.to_bytes())
        time.sleep(0.1)
    return {}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="sleevelink bench robots", description=__doc__.splitlines()[0])
    p.add_argument("--json", type=json_out, metavar="OUT", help="write the results here")
    p.add_argument("--kinds", default=",".join(known_kinds()),
                   help=f"comma-separated (default {','.join(known_kinds())})")
    p.add_argument("--seconds", type=float, default=20.0, help="simulated seconds flat out (default 20)")
    p.add_argument("--paced-seconds", type=float, default=5.0, help="wall seconds measured at real time")
    p.add_argument("--warmup", type=float, default=2.0, help="wall seconds before measuring at real time")
    args = p.parse_args(argv)
    kinds = [k for k in args.kinds.split(",") if k]
    unknown = [k for k in kinds if k not in known_kinds()]
    if unknown:
        p.error(f"--kinds: unknown {unknown}; known: {', '.join(known_kinds())}")
    rows = []
    for kind in tqdm(kinds, desc="robots", file=sys.stderr):
        rid = f"bench-{kind}"
        wall_rtf, cpu_rtf = flat_out(kind, rid, args.seconds)
        bare_rtf, bare_cpu_rtf = bare(kind, rid, args.seconds)
        row = {"kind": kind, "id": rid, "realtime_factor": round(wall_rtf, 2),
               "realtime_factor_cpu": round(cpu_rtf, 2), "bare_realtime_factor": round(bare_rtf, 2),
               "bare_realtime_factor_cpu": round(bare_cpu_rtf, 2),
               "overhead_ratio": round(bare_cpu_rtf / cpu_rtf, 3)}
        row.update({k: (round(v, 4) if isinstance(v, float) else v)
                    for k, v in paced(kind, rid, args.paced_seconds, args.warmup).items()})
        rows.append(row)
        print(f"{kind:6s} realtime_factor {row['realtime_factor']:7.2f} (per CPU second "
              f"{row['realtime_factor_cpu']:.2f}; bare world {row['bare_realtime_factor_cpu']:.2f},"
              f" overhead_ratio {row['overhead_ratio']:.2f})   cpu_share {row['cpu_share']:.3f}"
              f"   (paced at {row['paced_realtime_factor']}x real time, mode {row['mode']})")
    out = {"robots": rows, "control_hz": 240, "flat_out_sim_s": args.seconds,
           "paced_wall_s": args.paced_seconds, "cpu_count": os.cpu_count(),
           "load_average": [round(x, 2) for x in os.getloadavg()]}
    if args.json:
        write_json(args.json, out)
    return 0
