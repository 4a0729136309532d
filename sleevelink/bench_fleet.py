"""`sleevelink bench fleet`: fleet traffic at full rates, robot-free.

Every agent is its own OS process speaking the real protocol through one router:
- sleeve ``s<i>``: EMG blocks (16 channels, 1 kHz, 10 ms blocks as the sleeve agent
  sends them), IMU at 100 Hz and a gesture decision every 25 ms (the sleeve's
  window step), stamped when sent;
- interpreter ``i<i>``: per decision of its sleeve, one VJ drive to each of its robots,
  published inside the subscriber callback with decision_t_ns = the decision's t_ns;
- robot ``r<j>``: applies each command in its callback and keeps applied_t_ns -
  decision_t_ns (decision-to-actuation latency), publishes RobotState at 30 Hz;
- recorder: subscribes to <ns>/** and counts every message per key, and for the
  streams that may drop (protocol/qos.py) the gaps in their sequence numbers, so
  loss is what the publishers sent minus what it got, and each drop stream's loss
  must be what the receiver counted itself.

A run is two phases through the same router: unloaded (1 sleeve, 1 robot) and
loaded (default 8 sleeves, 12 robots, 60 s). Each agent measures its resident
memory 5 s into the window, at its middle and at its end. The figures: latency
p50 / p99 / max, loaded p99 over unloaded p99, messages lost per stream, memory
growth (flat: at most 2 MB per agent over the second half).

    sleevelink bench fleet [--sleeves 8] [--robots 12] [--seconds 60] [--json FILE]

Without --connect it starts an embedded router on loopback; tests/multihost/load.py
runs the same agents in network namespaces, one host each.
"""

from __future__ import annotations

import argparse
import json
import string
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
import psutil

import deploy
from protocol.keys import STREAM_TYPES, parse_key
from protocol.messages import EmgBlock, GestureDecision, ImuSample, RobotCommand, RobotState, decode_map
from protocol.qos import counts_drops
from runtime.agent import now_ns
from runtime.children import stop
from runtime.drops import DropCounter
from runtime.json_file import json_out, write_json
from runtime.service import open_agent, service_parser
from runtime.session import free_port, loopback
from runtime.stats import percentiles

EMG_BLOCK_S = 0.010  # the sleeve agent's default --block-ms
EMG_CHANNELS = 16
IMU_PERIOD_S = 0.010
DECISION_PERIOD_S = 0.025
STATE_PERIOD_S = 1 / 30
MEMORY_WARMUP_S = 5.0
DRAIN_S = 3.0
STREAMS = ("emg", "imu", "gesture", "cmd", "state")  # what the bench agents publish


def stream(key: str) -> str:
    """The last chunk of a stream key (``emg``, ``cmd``...), empty for any other key."""
    parts = parse_key(key)
    return parts.stream if parts else ""


def stream_type(key: str) -> str | None:
    """The message type a stream key carries (``robot_cmd`` for ``.../cmd``), whatever its namespace."""
    parts = parse_key(key)
    return STREAM_TYPES.get((parts.kind, parts.stream)) if parts else None


def rss_mb() -> float:
    return psutil.Process().memory_info().rss / 2**20


class Window:
    """The measurement window shared by every agent of a phase (wall-clock seconds)."""

    def __init__(self, start: float, seconds: float):
        self.start, self.end = start, start + seconds

    def contains(self, t_ns: int) -> bool:
        """A message belongs to the window by its own stamp, for sender and recorder alike."""
        return self.start * 1e9 <= t_ns < self.end * 1e9

    def wait_start(self) -> None:
        time.sleep(max(0.0, self.start - time.time()))


class Meter:
    """Memory at MEMORY_WARMUP_S into the window, at its middle and at its end:
    buffers fill early and plateau, a leak keeps growing in the second half."""

    def __init__(self, window: Window):
        self.window = window
        self.rss = [0.0, 0.0, 0.0]
        self.cpu_s = 0.0  # this process's CPU time (all threads) inside the window

    def run_until_end(self) -> None:
        w = self.window
        w.wait_start()
        cpu0 = time.process_time()
        for i, at in enumerate((w.start + MEMORY_WARMUP_S, (w.start + w.end) / 2, w.end)):
            time.sleep(max(0.0, at - time.time()))
            self.rss[i] = rss_mb()
        self.cpu_s = time.process_time() - cpu0


def role_sleeve(agent, args, window: Window, out: dict) -> None:
    k = agent.keys
    emg = agent.publisher(k.sleeve_emg(agent.id))
    imu = agent.publisher(k.sleeve_imu(agent.id))
    gesture = agent.publisher(k.sleeve_gesture(agent.id))
    rng = np.random.default_rng(abs(hash(agent.id)) % 2**32)
    n = int(round(EMG_BLOCK_S * 1000))
    block = rng.normal(0, 0.1, (n, EMG_CHANNELS)).astype(np.float32)
    sent = {"emg": 0, "imu": 0, "gesture": 0}

    def put(pub, msg, name) -> None:
        if window.contains(msg.t_ns):
            pub.put(msg)
            sent[name] += 1

    agent.every(EMG_BLOCK_S, lambda: put(emg, EmgBlock(t_ns=now_ns(), samples=block), "emg"), "emg")
    agent.every(IMU_PERIOD_S, lambda: put(imu, ImuSample(t_ns=now_ns()), "imu"), "imu")
    agent.every(DECISION_PERIOD_S, lambda: put(gesture, GestureDecision(
        t_ns=now_ns(), class_name="point", class_index=1, confidence=0.9, window_ms=200.0), "gesture"),
        "gesture")
    out["counts"] = sent


def role_interpreter(agent, args, window: Window, out: dict) -> None:
    k = agent.keys
    pubs = [agent.publisher(k.robot_cmd(r)) for r in args.robots.split(",") if r]
    sent = {p.key: 0 for p in pubs}

    def on_decision(msg: GestureDecision, _key: str) -> None:
        t = now_ns()
        for p in pubs:  # inside the callback: the shared interface's latency rule
            p.put(RobotCommand(t_ns=t, ctype="VJ", name="drive", args={"linear": 0.0, "angular": 0.5},
                               ttl_ms=300, source=agent.id, decision_t_ns=msg.t_ns))
            if window.contains(t):
                sent[p.key] += 1

    agent.subscribe(k.sleeve_gesture(args.sleeve), GestureDecision, on_decision)
    out["counts"] = sent


def role_robot(agent, args, window: Window, out: dict) -> None:
    k = agent.keys
    state = agent.publisher(k.robot_state(agent.id))
    latency: list[float] = []
    applied = {"decision_t_ns": 0, "t_ns": 0}
    sent = {k.robot_state(agent.id): 0}

    def on_cmd(cmd: RobotCommand, _key: str) -> None:
        t = now_ns()
        applied.update(decision_t_ns=cmd.decision_t_ns, t_ns=t)
        if window.contains(cmd.t_ns):
            latency.append((t - cmd.decision_t_ns) / 1e6)

    def publish_state() -> None:
        t = now_ns()
        state.put(RobotState(t_ns=t, kind="rover", mode="vj", velocity=(0.0, 0.5),
                             applied_decision_t_ns=applied["decision_t_ns"], applied_t_ns=applied["t_ns"]))
        if window.contains(t):
            sent[state.key] += 1

    agent.subscribe(k.robot_cmd(agent.id), RobotCommand, on_cmd)
    agent.every(STATE_PERIOD_S, publish_state, "state")
    out["counts"] = sent
    out["latency_ms"] = latency


def role_recorder(agent, args, window: Window, out: dict) -> None:
    received: dict[str, int] = {}
    late = [0]  # window messages that arrived more than 250 ms after it closed
    drops = DropCounter(agent.keys)  # a bench publisher's first message in the window is seq 1

    def on_sample(sample) -> None:
        key = str(sample.key_expr)
        try:
            m = decode_map(sample.payload.to_bytes())
        except Exception:
            return
        # count what was sent inside the window: its publisher stamped it there
        t = m.get("t_ns", 0)
        if isinstance(t, int) and window.contains(t) and stream(key) in STREAMS:
            received[key] = received.get(key, 0) + 1
            drops.last_seq.setdefault(key, 0)
            drops.note(key, m.get("seq", 0))
            if time.time() > window.end + 0.25:
                late[0] += 1

    agent.subscribe_raw(agent.keys.all(), on_sample)
    out["received"] = received
    out["late"] = late
    out["dropped"] = drops.dropped


ROLE_FUNCS: dict[str, Callable] = {"sleeve": role_sleeve, "interpreter": role_interpreter,
                                   "robot": role_robot, "recorder": role_recorder}


def run_role(argv: list[str]) -> int:
    """One agent of a phase; prints its figures as one JSON line when the window ends."""
    p = service_parser("sleevelink bench fleet --role", "one agent of the fleet bench")
    p.add_argument("--role", choices=ROLE_FUNCS, required=True)
    p.add_argument("--start", type=float, required=True, help="window start, Unix seconds")
    p.add_argument("--seconds", type=float, required=True)
    p.add_argument("--sleeve", default="", help="interpreter: the sleeve it listens to")
    p.add_argument("--robots", default="", help="interpreter: the robots it commands")
    args = p.parse_args(argv)
    window = Window(args.start, args.seconds)
    agent = open_agent(args.role, args)
    agent.state = "running"
    out: dict = {"role": args.role, "id": args.id}
    with agent.lock:
        ROLE_FUNCS[args.role](agent, args, window, out)
    meter = Meter(window)
    meter.run_until_end()
    time.sleep(DRAIN_S)  # let the last messages of the window arrive
    with agent.lock:
        live = out.pop("counts", None)
        if live is not None:
            if args.role == "sleeve":
                out["sent"] = {getattr(agent.keys, f"sleeve_{s}")(agent.id): c for s, c in live.items()}
            else:
                out["sent"] = dict(live)
        out["received"] = dict(out.get("received", {}))
        out["dropped"] = {k: n for k, n in out.get("dropped", {}).items() if n}
        out["latency_ms"] = list(out.get("latency_ms", []))
        out["late"] = out.get("late", [0])[0]
        out["rss_mb"] = [round(x, 2) for x in meter.rss]
        out["cpu_s"] = round(meter.cpu_s, 3)
        out["handler_errors"] = agent.handler_errors
        out["decode_errors"] = sum(agent.decode_errors.values())
    print("RESULT " + json.dumps(out), flush=True)
    agent.close()
    return 0


# -- a phase: which agents, where, and the figures ---------------------------------
@dataclass
class AgentPlan:
    role: str
    id: str
    extra: list[str]


def plan(sleeves: int, robots: int) -> list[AgentPlan]:
    """Sleeve i drives robots i, i+sleeves, ...; every robot has exactly one interpreter."""
    out = [AgentPlan("recorder", "recorder", [])]
    out += [AgentPlan("robot", f"r{j}", []) for j in range(robots)]
    for i in range(sleeves):
        mine = [f"r{j}" for j in range(robots) if j % sleeves == i]
        out.append(AgentPlan("interpreter", f"i{i}", ["--sleeve", f"s{i}", "--robots", ",".join(mine)]))
    out += [AgentPlan("sleeve", f"s{i}", []) for i in range(sleeves)]
    return out


class Handle(Protocol):
    def wait(self, timeout: float) -> int: ...
    def output(self) -> str: ...


def role_argv(a: AgentPlan, start: float, seconds: float, zenoh_args: list[str]) -> list[str]:
    return [sys.executable, "-m", "sleevelink.bench_fleet", "--role", a.role, "--id", a.id,
            "--start", f"{start:.3f}", "--seconds", str(seconds), *a.extra, *zenoh_args]


def run_phase(spawn: Callable[[AgentPlan, list[str]], Handle], zenoh_args: Callable[[AgentPlan], list[str]],
              sleeves: int, robots: int, seconds: float, startup_s: float) -> dict:
    """Start every agent, wait for the window to pass, and collect each one's RESULT line."""
    agents = plan(sleeves, robots)
    start = time.time() + startup_s
    handles = [(a, spawn(a, role_argv(a, start, seconds, zenoh_args(a)))) for a in agents]
    results = []
    for a, h in handles:
        code = h.wait(timeout=max(10.0, start + seconds + DRAIN_S + 20 - time.time()))
        line = next((ln for ln in h.output().splitlines() if ln.startswith("RESULT ")), None)
        if code != 0 or line is None:
            raise RuntimeError(f"bench agent {a.id} ({a.role}) failed (exit {code}):\n{h.output()[-2000:]}")
        results.append(json.loads(line[len("RESULT "):]))
    late = time.time() - start - seconds
    return summarise(results, sleeves, robots, seconds, round(late, 2))


def summarise(results: list[dict], sleeves: int, robots: int, seconds: float, late_s: float = 0.0) -> dict:
    lat = np.asarray([x for r in results if r["role"] == "robot" for x in r["latency_ms"]])
    sent: dict[str, int] = {}
    for r in results:
        sent.update(r.get("sent", {}))
    rec = next(r for r in results if r["role"] == "recorder")
    received, counted = rec["received"], rec.get("dropped", {})
    lost = {k: n - received.get(k, 0) for k, n in sent.items() if n - received.get(k, 0) != 0}
    # protocol/qos.py's promises: a lossless stream loses nothing; a drop stream loses only what
    # the receiver counted (but for a last sample lost, which no later one can reveal)
    lossless_lost = {k: n for k, n in lost.items() if not counts_drops(stream_type(k))}
    uncounted = {k: n - counted.get(k, 0) for k, n in lost.items() if counts_drops(stream_type(k))
                 and not 0 <= n - counted.get(k, 0) <= 1}
    per_stream: dict[str, list[int]] = {}
    for k, n in sent.items():
        s = per_stream.setdefault(stream(k), [0, 0])
        s[0] += n
        s[1] += received.get(k, 0)
    growth = [r["rss_mb"][2] - r["rss_mb"][0] for r in results]
    second_half = [r["rss_mb"][2] - r["rss_mb"][1] for r in results]
    cmds_expected = sum(n for k, n in sent.items() if stream(k) == "cmd")
    return {
        "sleeves": sleeves, "robots": robots, "seconds": seconds,
        "latency_ms": percentiles(lat),
        "commands_sent": cmds_expected, "commands_applied": int(lat.size),
        "recorder": {"sent": sum(sent.values()), "received": sum(received.get(k, 0) for k in sent),
                     "late": next(r["late"] for r in results if r["role"] == "recorder"),
                     "lost": int(sum(max(0, v) for v in lost.values())),
                     "per_stream": {s: {"sent": v[0], "recorded": v[1]} for s, v in sorted(per_stream.items())},
                     "lost_by_key": lost, "lossless_lost_by_key": lossless_lost,
                     "dropped_counted": int(sum(counted.values())), "dropped_uncounted_by_key": uncounted},
        "memory_mb": {"max_growth": round(max(growth), 2), "mean_growth": round(float(np.mean(growth)), 2),
                      "max_growth_second_half": round(max(second_half), 2),
                      "max_rss": round(max(r["rss_mb"][2] for r in results), 1)},
        "errors": sum(r["handler_errors"] + r["decode_errors"] for r in results),
        # the agents' own CPU over the window, in cores (the router's is not included)
        "agents_cpu_cores": round(sum(r["cpu_s"] for r in results) / seconds, 3),
        "late_s": late_s,
    }


def phases(sleeves: int, robots: int, seconds: float, baseline_s: float) -> list[tuple[str, int, int, float]]:
    """Unloaded before and after the loaded phase: a shared machine's hiccup in one
    unloaded run then does not pass for the system's own figure."""
    return [("unloaded", 1, 1, baseline_s), ("loaded", sleeves, robots, seconds),
            ("unloaded_after", 1, 1, baseline_s)]


def compare(results: dict) -> dict:
    """The bars: p99 within 2x unloaded, the recorder's promises kept (nothing lost of the
    lossless streams, every drop counted), memory flat."""
    loaded = results["loaded"]
    unloaded_p99 = min(results[k]["latency_ms"]["p99"] for k in ("unloaded", "unloaded_after"))
    ratio = loaded["latency_ms"]["p99"] / max(unloaded_p99, 1e-6)
    rec = loaded["recorder"]
    return {"unloaded_p99": unloaded_p99, "p99_ratio": round(ratio, 2), "p99_within_2x": ratio <= 2.0,
            "recorder_lost": rec["lost"], "nothing_lost": rec["lost"] == 0,
            # protocol/qos.py: lossless streams lose nothing, drop streams lose only what is counted
            "promises_kept": not rec["lossless_lost_by_key"] and not rec["dropped_uncounted_by_key"],
            "memory_growth_mb": loaded["memory_mb"]["max_growth"],
            "memory_flat": loaded["memory_mb"]["max_growth_second_half"] <= MEMORY_FLAT_MB}


MEMORY_FLAT_MB = 2.0  # per agent, over the second half of the window


# -- local run ------------------------------------------------------------------------
class LocalHandle:
    def __init__(self, argv: list[str], log: Path):
        self.log = log
        fh = open(log, "wb")
        self.popen = subprocess.Popen(argv, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        fh.close()

    def wait(self, timeout: float) -> int:
        try:
            return self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            return self.popen.wait()

    def output(self) -> str:
        return self.log.read_text(errors="replace")


def deployment_configs(port: int, out: Path) -> tuple[list[str], list[str]]:
    """Router and client flags from the deployment's own templates (deploy/zenoh/, installed)."""
    ep = loopback(port)
    values = {"ROUTER_ADDR": "127.0.0.1", "ROUTER_PORT": str(port)}
    for name in ("router", "client"):
        text = string.Template((deploy.folder("zenoh") / f"{name}.json5").read_text()).substitute(values)
        (out / f"{name}.json5").write_text(text)
    return (["--zenoh-config", str(out / "router.json5"), "--listen", ep],
            ["--zenoh-config", str(out / "client.json5")])


def report(result: dict) -> str:
    lo, c = result["loaded"], result["verdict"]
    lines = [f"fleet bench: {lo['sleeves']} sleeves, {lo['robots']} robots, {lo['seconds']:.0f} s"]
    for name in ("unloaded", "loaded", "unloaded_after"):
        ph = result[name]
        lat = ph["latency_ms"]
        lines.append(f"  {name:14s} decision->actuation p50 {lat['p50'] or 0:.3f} ms  p99 {lat['p99'] or 0:.3f} ms"
                     f"  max {lat['max'] or 0:.3f} ms  (n={lat['n']});  recorder lost {ph['recorder']['lost']}"
                     f" of {ph['recorder']['sent']};  memory growth max {ph['memory_mb']['max_growth']:.2f} MB"
                     f" ({ph['memory_mb']['max_growth_second_half']:.2f} MB in the second half);"
                     f"  agents' CPU {ph['agents_cpu_cores']:.2f} cores")
    lines.append(f"  p99 loaded / best unloaded ({c['unloaded_p99']:.3f} ms) {c['p99_ratio']:.2f}"
                 f" (<= 2: {c['p99_within_2x']});"
                 f" nothing lost: {c['nothing_lost']}; QoS promises kept: {c['promises_kept']}"
                 f" ({lo['recorder']['dropped_counted']} telemetry drops counted); memory flat (<= {MEMORY_FLAT_MB} MB per agent in the"
                 f" second half): {c['memory_flat']}")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    if "--role" in argv:
        return run_role(argv)
    p = argparse.ArgumentParser(prog="sleevelink bench fleet", description=__doc__.splitlines()[0])
    p.add_argument("--sleeves", type=int, default=8)
    p.add_argument("--robots", type=int, default=12)
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--baseline-seconds", type=float, default=20.0, help="each unloaded phase")
    p.add_argument("--startup", type=float, default=12.0, help="seconds for every agent to come up")
    p.add_argument("--json", type=json_out, metavar="FILE", help="write the figures here")
    p.add_argument("--logs", default="out/bench/fleet-logs", help="one log per agent")
    args = p.parse_args(argv)
    if args.sleeves < 1 or args.robots < 1 or args.seconds <= MEMORY_WARMUP_S:
        p.error(f"need at least 1 sleeve, 1 robot and more than {MEMORY_WARMUP_S:.0f} s")
    logs = Path(args.logs)
    logs.mkdir(parents=True, exist_ok=True)
    router_args, zargs = deployment_configs(free_port(), logs)
    router = subprocess.Popen([sys.executable, "-m", "sleevelink.cli", "router", *router_args],
                              stdout=open(logs / "router.log", "wb"), stderr=subprocess.STDOUT)
    try:
        time.sleep(1.5)
        figures = {}
        for name, s, r, secs in phases(args.sleeves, args.robots, args.seconds, args.baseline_seconds):
            print(f"bench fleet: {name}: {s} sleeve(s), {r} robot(s), {secs:.0f} s ...", file=sys.stderr)
            figures[name] = run_phase(lambda a, argv, n=name: LocalHandle(argv, logs / f"{n}-{a.id}.log"),
                                     lambda a: zargs, s, r, secs, args.startup)
    finally:
        stop(router)
    result = {**figures, "verdict": compare(figures), "router": "embedded, loopback"}
    print(report(result))
    if args.json:
        write_json(args.json, result)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
