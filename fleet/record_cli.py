"""`sleevelink record`: the recorder agent (and `sleevelink record repair|export`).

Samples come through Zenoh FIFO channel handlers (no Python callback per
sample on Zenoh's threads); the main thread drains them into the recorder.
When the FIFO is full Zenoh waits, and publishers with congestion control
BLOCK wait with it, so nothing is lost while the disk keeps up.
"""

from __future__ import annotations

import json
import queue
import sys
import time
from pathlib import Path
from typing import Any

import zenoh

from runtime.agent import Agent
from runtime.service import open_agent, service_parser

from .keyexprs import key_expr
from .recorder import Recorder, RecorderConfig

# `sleevelink record <tool> ...`: tools on finished recordings
TOOLS = {"repair": ".repair", "export": ".foxglove_export"}
BATCH = 4096  # samples drained per FIFO before the chunk timer is checked again
IDLE_S = 0.002


def build_parser():
    p = service_parser("sleevelink record", "record Zenoh traffic to MCAP", default_id="recorder")
    p.add_argument("--out", default="recordings", metavar="DIR", help="directory for .mcap files")
    p.add_argument("--keys", action="append", metavar="KEYEXPR",
                   help="key expression to record, repeatable (default '<namespace>/**')")
    rot = p.add_mutually_exclusive_group()
    rot.add_argument("--rotate-mb", type=float, metavar="N", help="start a new file after N MB")
    rot.add_argument("--rotate-s", type=float, metavar="N", help="start a new file after N seconds")
    p.add_argument("--manifest", metavar="FILE", help="deployment manifest kept as MCAP metadata")
    p.add_argument("--chunk-s", type=float, default=1.0, help="close a chunk after this much data (s)")
    p.add_argument("--chunk-mb", type=float, default=1.048576, help="... or after this many MB (default 1 MiB)")
    p.add_argument("--fifo", type=int, default=1 << 16, help="Zenoh FIFO capacity (samples)")
    p.add_argument("--status-timeout", type=float, default=1.0,
                   help="how long to collect every agent's status at start (s)")
    p.add_argument("--no-fsync", action="store_true", help="do not fsync after each chunk")
    return p


def start_metadata(agent: Agent, args, keys: list[str]) -> list[tuple[str, dict[str, str]]]:
    meta = [("recorder", {"id": agent.id, "namespace": agent.keys.namespace, "keys": json.dumps(keys),
                          "started_ns": str(time.time_ns()), "host": agent.status()["host"]})]
    if args.manifest:
        meta.append(("manifest", {"path": args.manifest, "text": Path(args.manifest).read_text()}))
    statuses = {}
    for reply in agent.session.get(agent.keys.all_status(), timeout=args.status_timeout):
        if reply.ok is not None:
            key = str(reply.ok.key_expr)
            if key != agent.keys.status(agent.kind, agent.id):
                statuses[key] = reply.ok.payload.to_string()
    meta.append(("status", statuses))
    return meta


class ModelWatch:
    """Attach the calibration report of every model a sleeve uses, even one put before we came up.

    A sleeve puts its report on ``<ns>/sleeve/<id>/calibration`` when it starts using a model,
    and the recorder attaches each one it receives. One put before the recorder was listening
    is found here: every ``period_s`` the recorder asks every sleeve's status (a non-blocking
    get; replies are handled on the receive thread) and, for a model whose report it has not
    attached, asks that sleeve's calibration queryable for the report.
    """

    def __init__(self, agent: Agent, period_s: float = 2.0):
        self.agent = agent
        self.period_s = period_s
        self.asked: set[tuple[str, str]] = set()
        self.replies: queue.SimpleQueue = queue.SimpleQueue()
        self.next_s = 0.0
        self.statuses = 0  # sleeve status replies looked at

    def status(self) -> dict[str, Any]:
        return {"sleeve_statuses": self.statuses, "reports_asked": sorted(f"{s}/{m}" for s, m in self.asked)}

    def _on_status(self, reply) -> None:
        if reply.ok is not None:
            self.replies.put(("status", "", reply.ok.payload.to_bytes()))

    def _on_report(self, sid: str):
        def on_reply(reply) -> None:
            if reply.ok is not None:
                self.replies.put(("report", sid, reply.ok.payload.to_bytes()))
        return on_reply

    def poll(self, rec: Recorder, now_s: float) -> None:
        keys = self.agent.keys
        if now_s >= self.next_s:
            self.next_s = now_s + self.period_s
            self.agent.session.get(keys.status("sleeve", "*"), self._on_status, timeout=1.0)
        while not self.replies.empty():
            what, sid, data = self.replies.get_nowait()
            try:
                msg = json.loads(data)
            except ValueError:
                continue
            if not isinstance(msg, dict):
                continue
            if what == "report":
                if isinstance(msg.get("report"), dict) and msg["report"].get("model_id"):
                    rec.attach_calibration(sid, json.dumps(msg["report"]).encode(), time.time_ns())
                continue
            self.statuses += 1
            sid, model = str(msg.get("id", "")), str(msg.get("model_id", ""))
            if sid and model and (sid, model) not in rec.calibrations and (sid, model) not in self.asked:
                self.asked.add((sid, model))
                self.agent.session.get(keys.sleeve_calibration(sid), self._on_report(sid),
                                       payload=json.dumps({"action": "report"}), timeout=5.0)


def drain(subs: list, rec: Recorder, limit: int) -> int:
    n = 0
    for sub in subs:
        for _ in range(limit):
            s = sub.try_recv()
            if s is None:
                break
            data = s.payload.to_bytes()
            if data:  # a delete carries no payload
                rec.on_sample(str(s.key_expr), data, time.time_ns(), s.encoding)
            n += 1
    return n


def run(agent: Agent, rec: Recorder, models: ModelWatch, subs: list, fifo: int) -> None:
    agent.install_signal_handlers()
    agent.state = "recording"
    while not agent.stopping:
        n = drain(subs, rec, BATCH)
        rec.tick(time.time_ns())
        models.poll(rec, time.monotonic())
        if rec.stopped.is_set() and agent.state == "recording":
            agent.state = f"stopped: {rec.error}"
        if not n:
            time.sleep(IDLE_S)
    drain(subs, rec, fifo)  # what was queued when the stop came
    for sub in subs:
        sub.undeclare()


def check_args(args) -> str:
    """The first problem with the command line, in words, or ''."""
    if args.manifest and not Path(args.manifest).is_file():
        return f"--manifest {args.manifest}: no such file"
    for flag in ("rotate_mb", "rotate_s", "chunk_s", "chunk_mb"):
        v = getattr(args, flag)
        if v is not None and not v > 0:
            return f"--{flag.replace('_', '-')} {v}: must be positive"
    if args.fifo < 1:
        return f"--fifo {args.fifo}: must be at least 1"
    try:
        for k in args.keys or []:
            key_expr(k)
        Path(args.out).mkdir(parents=True, exist_ok=True)
    except ValueError as e:
        return str(e)
    except OSError as e:
        return f"--out {args.out}: cannot create ({e.strerror})"
    return ""


def main(argv: list[str]) -> int:
    argv = list(argv)
    if argv and argv[0] in TOOLS:
        import importlib
        return importlib.import_module(TOOLS[argv[0]], __package__).main(argv[1:])
    args = build_parser().parse_args(argv)
    problem = check_args(args)
    if problem:
        print(f"sleevelink record: {problem}", file=sys.stderr)
        return 2
    agent = open_agent("recorder", args)
    keys = args.keys or [agent.keys.all()]
    cfg = RecorderConfig(
        out_dir=args.out, rec_id=agent.id, namespace=agent.keys.namespace, chunk_s=args.chunk_s,
        chunk_bytes=int(args.chunk_mb * 1e6),
        rotate_bytes=int(args.rotate_mb * 1e6) if args.rotate_mb else None,
        rotate_s=args.rotate_s, fsync=not args.no_fsync)
    rec = Recorder(cfg, agent.log)
    models = ModelWatch(agent)
    agent.status_extra = lambda: {**rec.status(), "model_watch": models.status()}
    try:
        subs = [zenoh.ext.declare_advanced_subscriber(agent.session, k, zenoh.handlers.FifoChannel(args.fifo))
                for k in keys]
        misses = [sub.sample_miss_listener(lambda m: rec.on_miss(f"{m.source.zid}/{m.source.eid}", m.nb))
                  for sub in subs]
        rec.start(start_metadata(agent, args, keys))
        run(agent, rec, models, subs, args.fifo)
        for m in misses:
            m.undeclare()
    finally:
        rec.finish()
        agent.close()
    return 1 if rec.error else 0


if __name__ == "__main__":
    import sys

    sys.exit(main(sys.argv[1:]))
