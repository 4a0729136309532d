"""`sleevelink demo`: the three-robot field day, end to end, as separate processes.

A simulated sleeve driven by the scenario's operator script calibrates itself,
then performs the demonstrations of seed 000 §V; an interpreter, two rovers, an
arm, a hand and the recorder run as their own processes over Zenoh on
loopback. Nothing injects commands: every robot command comes from a gesture
decision on simulated EMG. The demo only watches, then judges each step on what
the fleet published, and reports latency against a bare three-hop Zenoh relay
measured in the same run.

The report's top level carries what says whether the run held on this machine:
``latency_ratio_p99`` (decision-to-actuation p99 over the bare relay's p99),
``deadman_stops`` and ``false_deadman_stops`` (stops while the operator held a
commanding gesture: the control path, not the operator, went quiet),
``load_average`` and ``yardstick_pybullet_steps_per_s`` (sleevelink/yardstick.py,
before and after the run).
"""

from __future__ import annotations

import argparse
import os
import struct
import subprocess
import sys
import threading
import time
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import yaml
import zenoh

import deploy
from protocol.keys import Keys, parse_key
from protocol.messages import EmgBlock, GestureDecision, Message, RobotCommand, RobotEvent, RobotState, decode
from protocol.qos import QOS
from protocol.schema import ProtocolError
from runtime.agent import zenoh_qos
from runtime.discovery import all_statuses, wait_alive
from runtime.json_file import json_out, write_json
from runtime.logs import setup_logging
from runtime.session import SessionError, ZenohSettings, free_port, loopback
from runtime.stats import percentiles
from sleevelink.launcher import Launcher, LaunchError
from sleevelink.manifest import load_manifest

from . import experiment
from .demo_checks import CHECKS, Evidence, Record
from .scenario import ClosedLoopDoc, Scenario, ScenarioError, load_scenario
from .yardstick import pybullet_steps_per_s

DEFAULT_SCENARIO = "field-day"
PING_HZ = 100.0
STARTUP_TIMEOUT_S = 90.0
DEADMAN_MS = 300.0   # the robots' default (robot_agents --deadman-ms)
CONTINUOUS = ("VJ", "MM", "FSM")  # the command types that arm a robot's deadman (docs/ARCHITECTURE.md)
YARDSTICK_S = 1.0
VIZ_TIMEOUT_S = 300.0


# Four physics worlds share this host with the sleeve and the interpreter: when the CPU is short,
# physics gives way first (each robot runs its physics and telemetry threads below its command
# callbacks: --physics-nice) and the control path goes first, above anything else on the host (a
# CPU hog beside the demo) when the launcher may raise priorities (CAP_SYS_NICE; without it the
# agents say so and run at 0). The bare three-hop relays run at the control path's priority, so
# that latency_ratio_p99 compares like with like. The recorder stays at 0: what it promises not to
# lose is sent with congestion control "block", and a starved recorder would hold those back.
CONTROL_NICE = -5
SLEEVE_ID = "s1"


class DemoError(RuntimeError):
    """The deployment did not come up; the message says which part, agents.log says why."""


def build_manifest(scenario: Scenario, out: Path, port: int, namespace: str) -> Path:
    """The deployment: one process per agent, all peers of the recorder's listening port."""
    hub, keys = loopback(port), Keys(namespace)
    operator = out / "operator.yaml"
    operator.write_text(yaml.safe_dump(scenario.operator_script(), sort_keys=False))
    extra = scenario.agent_args

    def agent(service: str, aid: str, *args: str) -> dict[str, Any]:
        return {"service": service, "id": aid, "args": [*args, *extra.get(aid, [])]}

    path = out / "manifest.yaml"
    agents = [
        {**agent("record", "rec1", "--out", str(out), "--manifest", str(path)), "listen": [hub]},
        agent("robot", "rover1", "rover"),
        agent("robot", "rover2", "rover"),
        agent("robot", "arm1", "arm"),
        agent("robot", "hand1", "hand"),
        {**agent("interpreter", "i1", "--sleeve", SLEEVE_ID), "nice": CONTROL_NICE},
        # --recalibrate: a second run into the same --out performs the same operator script
        # (calibration, then timeline) instead of reusing the stored model, so the sleeve's
        # sample clock, and what drifts with it (IMU yaw, fatigue), matches the scenario's steps
        {**agent("sleeve", SLEEVE_ID, "--source", "sim", "--script", str(operator), "--recalibrate",
                 "--model-dir", str(out / "models")), "nice": CONTROL_NICE},
    ]
    relay = [sys.executable, "-m", "sleevelink.relay"]
    for i in (1, 2):  # the bare three-hop path: demo -> relay1 -> relay2 -> demo
        agents.append({"command": relay, "id": f"relay{i}", "nice": CONTROL_NICE,
                       "args": ["--from-key", keys.bench(f"hop{i - 1}"), "--to-key", keys.bench(f"hop{i}")]})
    doc = {"name": f"demo-{scenario.name}", "namespace": namespace,
           "zenoh": {"mode": "peer", "connect": [hub]}, "agents": agents}
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


class Observer:
    """What the checks read, decoded, with its receive time: the robots' and the interpreter's
    streams, the sleeve's decisions and cues, e-stops. Not the sleeve's EMG and IMU (hundreds of
    samples a second the checks never read): the observer shares the host with the control path,
    and of EMG it needs only the first block's time (``wait_first_emg`` then drops the subscriber)."""

    def __init__(self, session: zenoh.Session, keys: Keys, sleeve: str):
        self.keys = keys
        self.records: list[Record] = []
        self.first_emg_t_ns: int | None = None
        self.bad = Counter()
        self.hop_ms: list[float] = []
        self._lock = threading.Lock()
        watched = (keys.all_of("robot"), keys.all_of("interpreter"), keys.sleeve_gesture(sleeve),
                   keys.sleeve_feedback(sleeve), keys.estop())
        self._subs = [*(session.declare_subscriber(k, self._on_sample) for k in watched),
                      session.declare_subscriber(keys.bench("hop2"), self._on_hop)]
        self._emg = session.declare_subscriber(keys.sleeve_emg(sleeve), self._on_emg)

    def _decoded(self, sample: zenoh.Sample, key: str) -> Message | None:
        try:
            return decode(sample.payload.to_bytes())
        except ProtocolError:
            self.bad[key] += 1
            return None

    def _on_sample(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        if key.endswith("/status"):
            return
        recv = time.time_ns()
        msg = self._decoded(sample, key)
        if msg is not None:
            with self._lock:
                self.records.append(Record(recv, key, msg))

    def _on_emg(self, sample: zenoh.Sample) -> None:
        if self.first_emg_t_ns is None:
            msg = self._decoded(sample, str(sample.key_expr))
            if isinstance(msg, EmgBlock):
                self.first_emg_t_ns = msg.t_ns

    def stop_emg(self) -> None:
        if self._emg is not None:
            self._emg.undeclare()
            self._emg = None

    def _on_hop(self, sample: zenoh.Sample) -> None:
        (sent,) = struct.unpack("<q", sample.payload.to_bytes()[:8])
        self.hop_ms.append((time.time_ns() - sent) / 1e6)

    def snapshot(self) -> list[Record]:
        with self._lock:
            return list(self.records)


def ping_loop(session: zenoh.Session, keys: Keys, stop: threading.Event) -> None:
    pub = session.declare_publisher(keys.bench("hop0"), **zenoh_qos(QOS["robot_cmd"]))
    period = 1.0 / PING_HZ
    while not stop.wait(period):
        pub.put(struct.pack("<q", time.time_ns()) + bytes(56))


def decision_latency_ms(records: list[Record]) -> list[float]:
    """Window end on the sleeve -> the robot applying the command it caused (one per decision)."""
    seen: dict[tuple[str, int], float] = {}
    for r in records:
        m = r.msg
        if isinstance(m, RobotState) and m.applied_decision_t_ns > 0 and m.applied_t_ns > 0:
            seen.setdefault((r.key, m.applied_decision_t_ns), (m.applied_t_ns - m.applied_decision_t_ns) / 1e6)
    return list(seen.values())


def confusion(records: list[Record], t_from_ns: int, names: dict[int, str]) -> dict[str, Any]:
    """Decisions on the run against the script's ground truth (the label each carries)."""
    counts: dict[str, Counter] = defaultdict(Counter)
    n = correct = 0
    for r in records:
        m = r.msg
        if isinstance(m, GestureDecision) and m.t_ns >= t_from_ns and m.label >= 0:
            truth = names.get(m.label, str(m.label))
            pred = "rejected" if m.rejected else m.class_name
            counts[truth][pred] += 1
            n += 1
            correct += pred == truth
    return {"decisions": n, "accuracy": round(correct / n, 4) if n else None,
            "counts": {t: dict(c) for t, c in sorted(counts.items())}}


def deadman_stops(records: list[Record], scenario: Scenario, t0_ns: int, window_ms: float) -> list[dict[str, Any]]:
    """Every deadman stop, and whether it was false: the operator held commanding (non-rest)
    gestures over the whole deadman time plus one window before it, the sleeve read every
    window of that time as what was held (``misread_windows`` 0), and the interpreter's
    continuous commands to that robot did not end there (one was sent while the deadman ran
    out, or within one window after it): decisions kept asking for motion, so only a late
    control path can have let the deadman expire. A stop after the operator let go, or
    switched to a gesture that sends no continuous command, or while the classifier misread
    the held gesture (the deadman doing its job on a misread), is not false."""
    held = [(a, b) for a, b, g in scenario.gesture_spans() if g != "rest"]
    lookback_s = (DEADMAN_MS + window_ms) / 1e3
    sent: dict[str, list[int]] = defaultdict(list)  # continuous commands' stamps per robot
    misread: list[int] = []  # stamps of decisions that named another gesture than the one performed
    for r in records:
        m = r.msg
        if isinstance(m, RobotCommand) and m.ctype in CONTINUOUS and m.name != "stop":
            sent[parse_key(r.key).id].append(m.t_ns)
        elif isinstance(m, GestureDecision) and m.label >= 0 and (m.rejected or m.class_index != m.label):
            misread.append(m.t_ns)
    out = []
    for r in records:
        m = r.msg
        if not (isinstance(m, RobotEvent) and m.event == "deadman"):
            continue
        robot, t = parse_key(r.key).id, (m.t_ns - t0_ns) / 1e9
        lapse_ns = m.t_ns - int(float(m.data.get("age_ms", DEADMAN_MS)) * 1e6)
        went_on = any(lapse_ns < c <= m.t_ns + window_ms * 1e6 for c in sent[robot])
        wrong = sum(lapse_ns - window_ms * 1e6 <= d <= m.t_ns for d in misread)
        out.append({"robot": robot, "t_s": round(t, 3), "age_ms": m.data.get("age_ms"), "misread_windows": wrong,
                    "false": went_on and wrong == 0 and _covered(held, t - lookback_s, t)})
    return out


def _covered(spans: list[tuple[float, float]], lo: float, hi: float) -> bool:
    """Whether consecutive spans cover [lo, hi] without a gap."""
    t = lo
    for a, b in sorted(spans):
        if a <= t + 1e-9 < b:
            t = b
            if t >= hi:
                return True
    return False


def _window_ms(records: list[Record]) -> float:
    w = [r.msg.window_ms for r in records if isinstance(r.msg, GestureDecision)]
    return max(w) if w else 240.0


def require_alive(session: zenoh.Session, keys: Keys, expected: set[tuple[str, str]], timeout: float) -> None:
    missing = wait_alive(session, keys, expected, timeout)
    if missing:
        raise DemoError(f"agents not up after {timeout:.0f} s: {', '.join(f'{k}:{i}' for k, i in sorted(missing))}")


def judge(scenario: Scenario, records: list[Record], keys: Keys, t0_ns: int) -> list[dict[str, Any]]:
    steps = []
    for step in scenario.steps:
        lo = t0_ns + int(step.start_s * 1e9)
        hi = t0_ns + int((step.end_s + scenario.settle_s) * 1e9)
        ev = Evidence(records, keys, lo, hi)
        try:
            ok, measures, detail = CHECKS[step.check](ev, **step.params)
        except TypeError as e:
            ok, measures, detail = False, {}, f"bad parameters for check {step.check}: {e}"
        steps.append({"name": step.name, "ok": bool(ok), "check": step.check,
                      "t_s": [round(step.start_s, 2), round(step.end_s, 2)], **measures,
                      **({"detail": detail} if detail else {})})
    return steps


def run(scenario: Scenario, out: Path, spawn_viewer: bool = False, log=None) -> dict[str, Any]:
    out.mkdir(parents=True, exist_ok=True)
    namespace = "sleevelink"
    keys = Keys(namespace)
    port = free_port()
    manifest = load_manifest(build_manifest(scenario, out, port, namespace))
    logfile = open(out / "agents.log", "w")
    launcher = Launcher(manifest, out=logfile)
    t_start = time.monotonic()
    yardstick = [round(pybullet_steps_per_s(YARDSTICK_S))]  # before the fleet starts
    launcher.start()
    stop = threading.Event()
    report: dict[str, Any] = {"scenario": scenario.name, "ok": False}
    try:
        settings = ZenohSettings(mode="peer", connect=[loopback(port)])
        session = _open_retrying(settings)
        with session:
            observer = Observer(session, keys, SLEEVE_ID)
            expected = {("robot", a.id) for a in manifest.agents if a.service == "robot"}
            expected |= {("sleeve", SLEEVE_ID), ("interpreter", "i1"), ("recorder", "rec1")}
            _say(log, f"waiting for {len(expected)} agents")
            require_alive(session, keys, expected, STARTUP_TIMEOUT_S)
            threading.Thread(target=ping_loop, args=(session, keys, stop), daemon=True).start()
            _say(log, "agents up; the sleeve calibrates from its operator script")
            t0_ns = _wait_timeline_start(observer, launcher)
            _say(log, f"timeline started ({scenario.duration_s:.0f} s of operator script)")
            _follow(scenario, t0_ns, log)
            stop.set()
            report["robots"], report["sleeve_behind_sample_clock_ms"] = _agent_figures(session, keys)
            records = observer.snapshot()
            vocab = _vocab_names(scenario)
            report["steps"] = judge(scenario, records, keys, t0_ns)
            report["classification"] = confusion(records, t0_ns, vocab)
            lat, hop = percentiles(decision_latency_ms(records)), percentiles(observer.hop_ms)
            report["latency_ms"] = lat
            report["zenoh_3hop_ms"] = hop
            report["latency_ratio_p99"] = round(lat["p99"] / hop["p99"], 2) if lat["p99"] and hop["p99"] else None
            stops = deadman_stops(records, scenario, t0_ns, _window_ms(records))
            report["deadman_stops"] = len(stops)
            report["false_deadman_stops"] = sum(s["false"] for s in stops)
            report["deadman"] = stops
            report["load_average"] = [round(x, 2) for x in os.getloadavg()]  # 1, 5, 15 min, as the run ends
            report["bad_payloads"] = dict(observer.bad)
    finally:
        stop.set()
        launcher.stop()
        logfile.close()
    yardstick.append(round(pybullet_steps_per_s(YARDSTICK_S)))  # and after it stopped
    report["yardstick_pybullet_steps_per_s"] = yardstick
    if scenario.closed_loop is not None and report.get("steps"):
        _say(log, f"closed loop: {scenario.closed_loop.experiment} {scenario.closed_loop.method}, "
                  "a simulated operator who watches the robot and reacts")
        report["closed_loop"], step = closed_loop(scenario.closed_loop)
        report["steps"].append(step)
    crashed = {c.spec.id: c.exit_codes for c in launcher.children
               if any(code not in (0, -15) for code in c.exit_codes)}
    report["crashed_agents"] = crashed
    report["mcap"] = sorted(str(p) for p in out.glob("*.mcap"))
    report["rrd"] = _to_rrd(report["mcap"], out, spawn_viewer)
    report["agents_log"] = str(out / "agents.log")
    report["duration_s"] = round(time.monotonic() - t_start, 1)
    report["ok"] = (bool(report.get("steps")) and all(s["ok"] for s in report["steps"]) and not crashed
                    and report.get("false_deadman_stops") == 0)
    return report


def closed_loops() -> dict[str, tuple[str, ...]]:
    """What a scenario's closed_loop may name: each one-trial experiment and its methods."""
    return {name: methods for name, (methods, _) in experiment.TRIALS.items()}


def closed_loop(loop: ClosedLoopDoc) -> tuple[dict[str, Any], dict[str, Any]]:
    """The scenario's closed-loop trial (sleevelink/experiment.py: the same cores, in this process
    on a simulated clock), and its step for the report."""
    trial = experiment.TRIALS[loop.experiment][1](loop.method, loop.seed, loop.emg)
    trial = {k: v for k, v in trial.items() if k != "trajectory_xy"}
    measures = {k: trial[k] for k in ("time_s", "attempts", "placement_error_m", "goal_error_m",
                                      "collisions", "decision_error_rate") if k in trial}
    step = {"name": f"closed loop: {loop.experiment} by {loop.method}, {experiment.LABEL}, --emg {loop.emg}",
            "ok": bool(trial["success"]), "check": "closed_loop", **measures,
            "detail": "; ".join(trial.get("failures", []) + trial["corrections"])}
    return {**trial, "operator": experiment.LABEL, "execution": experiment.EXECUTION}, step


def _agent_figures(session: zenoh.Session, keys: Keys) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """How the agents fared as the timeline ends: each robot, how far its physics gave way and what
    it dropped; the sleeve, how far it fell behind its sample clock (the head of the control path)."""
    robots, sleeve = {}, None
    for (kind, aid), st in all_statuses(session, keys, 3.0).items():
        if kind == "robot":
            robots[aid] = {k: st.get(k) for k in ("realtime_factor_achieved", "physics_steps_dropped",
                                                  "dropped", "latency")}
        elif kind == "sleeve" and aid == SLEEVE_ID:
            sleeve = st.get("behind_sample_clock_ms")
    return robots, sleeve


def _open_retrying(settings: ZenohSettings, timeout: float = 20.0) -> zenoh.Session:
    deadline = time.monotonic() + timeout
    while True:
        try:
            return settings.open()
        except SessionError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.3)


def _wait_timeline_start(observer: Observer, launcher: Launcher, timeout: float = STARTUP_TIMEOUT_S) -> int:
    """The sleeve publishes EMG only once calibrated; its first block starts the timeline."""
    deadline = time.monotonic() + timeout
    while observer.first_emg_t_ns is None:
        launcher.poll()
        if time.monotonic() > deadline:
            raise DemoError("the sleeve published no EMG: calibration did not finish")
        time.sleep(0.05)
    observer.stop_emg()
    return observer.first_emg_t_ns


def _follow(scenario: Scenario, t0_ns: int, log) -> None:
    """Wait out the timeline, announcing each step as it starts."""
    for step in sorted(scenario.steps, key=lambda s: s.start_s):
        _sleep_until(t0_ns + int(step.start_s * 1e9))
        _say(log, f"  {step.start_s:6.1f} s  {step.name}")
    _sleep_until(t0_ns + int((scenario.duration_s + scenario.settle_s) * 1e9))


def _sleep_until(t_ns: int) -> None:
    delay = (t_ns - time.time_ns()) / 1e9
    if delay > 0:
        time.sleep(delay)


def _vocab_names(scenario: Scenario) -> dict[int, str]:
    from protocol.vocabulary import load_vocabulary
    vocab = load_vocabulary(str(scenario.operator.get("vocabulary", "biosleeve16")))
    return dict(enumerate(vocab.names))


def _to_rrd(mcaps: list[str], out: Path, spawn: bool) -> str | None:
    """The recording as a rerun file (and a viewer, if asked), by `sleevelink viz`."""
    if not mcaps:
        return None
    rrd = out / "field-day.rrd"
    cmd = [sys.executable, "-m", "sleevelink.cli", "viz", mcaps[0], "-o", str(rrd)]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=VIZ_TIMEOUT_S)
    except subprocess.TimeoutExpired:  # a starved host: the report stands without the .rrd
        print(f"viz: the .rrd was not written in {VIZ_TIMEOUT_S:.0f} s (make it later with"
              f" `sleevelink viz {mcaps[0]} -o {rrd}`)", file=sys.stderr)
        return None
    if done.returncode != 0:
        print(f"viz failed: {done.stderr.strip()[-500:]}", file=sys.stderr)
        return None
    if spawn:
        subprocess.Popen([sys.executable, "-m", "sleevelink.cli", "viz", mcaps[0], "--spawn"])
    return str(rrd)


def _say(log, text: str) -> None:
    print(text, file=log or sys.stdout, flush=True)


def print_report(report: dict[str, Any], out=sys.stdout) -> None:
    print(f"\nfield day: {'OK' if report['ok'] else 'FAILED'} ({report.get('duration_s')} s)", file=out)
    for s in report.get("steps", []):
        measures = {k: v for k, v in s.items() if k not in ("name", "ok", "check", "t_s", "detail")}
        line = ", ".join(f"{k}={v}" for k, v in measures.items())
        print(f"  [{'ok' if s['ok'] else 'FAIL'}] {s['name']}: {line}"
              + (f"  -- {s['detail']}" if s.get("detail") else ""), file=out)
    c = report.get("classification") or {}
    print(f"classification on the run: {c.get('decisions')} decisions, accuracy {c.get('accuracy')}", file=out)
    lat, hop = report.get("latency_ms") or {}, report.get("zenoh_3hop_ms") or {}
    print(f"decision-to-actuation latency ms: p50 {lat.get('p50')} p95 {lat.get('p95')} p99 {lat.get('p99')} "
          f"(n={lat.get('n')})", file=out)
    print(f"bare zenoh 3-hop ms:              p50 {hop.get('p50')} p95 {hop.get('p95')} p99 {hop.get('p99')} "
          f"(n={hop.get('n')}); ratio p99 {report.get('latency_ratio_p99')}", file=out)
    behind = report.get("sleeve_behind_sample_clock_ms") or {}
    print(f"  sleeve: behind its sample clock at most {behind.get('max')} ms", file=out)
    for rid, f in (report.get("robots") or {}).items():
        print(f"  {rid}: physics at {f.get('realtime_factor_achieved')}x real time,"
              f" {f.get('physics_steps_dropped')} steps dropped", file=out)
    print(f"deadman stops {report.get('deadman_stops')}, false {report.get('false_deadman_stops')};"
          f" load average {report.get('load_average')};"
          f" yardstick {report.get('yardstick_pybullet_steps_per_s')} PyBullet steps/s"
          f" (plane + husky + kuka, before / after)", file=out)
    if report.get("crashed_agents"):
        print(f"crashed agents: {report['crashed_agents']}", file=out)
    print(f"recording: {', '.join(report.get('mcap') or [])}  rerun: {report.get('rrd')}", file=out)


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="sleevelink demo", description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default=DEFAULT_SCENARIO,
                   help=f"scenario file, or an installed one by name: {', '.join(deploy.names('scenarios'))}"
                        f" (default {DEFAULT_SCENARIO})")
    p.add_argument("--out", default="out/demo", help="folder for the recording, the .rrd and logs")
    p.add_argument("--json", type=json_out, metavar="FILE", help="write the report as JSON")
    p.add_argument("--spawn-viewer", action="store_true", help="open rerun on the recording (needs a display)")
    args = p.parse_args(argv)
    setup_logging()
    try:
        scenario = load_scenario(args.scenario, set(CHECKS), closed_loops())
    except ScenarioError as e:
        print(f"sleevelink demo: {e}", file=sys.stderr)
        return 2
    try:
        report = run(scenario, Path(args.out), args.spawn_viewer)
    except (DemoError, LaunchError) as e:
        print(f"sleevelink demo: {e} (agent logs: {Path(args.out) / 'agents.log'})", file=sys.stderr)
        return 1
    print_report(report)
    if args.json:
        write_json(args.json, report, default=str)
    return 0 if report["ok"] else 1
