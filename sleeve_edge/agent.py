"""`sleevelink sleeve --id s1 --source sim|dataset:PATH|mcap:PATH|lsl:PROP=VALUE|brainflow:BOARD`: the edge sleeve agent.

Publishes emg blocks (decimated or off), imu, one gesture decision per window,
and answers calibration queries on Keys.sleeve_calibration(id). The model is
--model FILE, or the one stored on this host (--model-dir), reloaded at start;
the simulated sleeve calibrates itself from its operator script when no
compatible model is stored. A live source (LSL, BrainFlow) without a model
streams, reports its health and rate in status and waits for calibration.

Every source's stream health (health.py) is checked block by block: while it
is unhealthy every decision goes out rejected with the reason, and a lost
stream is announced on the gesture key (a rejected decision, reason
"stream_lost", every ANNOUNCE_S) until samples come back; then the pipeline
starts afresh (filter settling, a full window) and decisions resume.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np

from protocol.messages import EmgBlock, Feedback, GestureDecision, ImuSample
from protocol.vocabulary import load_vocabulary
from runtime.agent import now_ns
from runtime.service import open_agent, service_parser

from . import model_store
from .calibration import calibrate, calibrate_adapted, load_recordings, save_recordings
from .core import EdgeCore, rest_index
from .emg_batch import EMG_EVERY, EmgBatch
from .filters import StreamingFilter
from .haptics import HapticOut
from .health import StreamHealth
from .pitch import parse_edges
from .settings import DEFAULTS, PRESETS, defaults_for
from .sources import script as scripts
from .sources.live import McapSource, SessionSource, SimSource, Source, open_dataset
from .sources.recording import LoadError
from .sources.sim import Nuisances

REACTION_S = 0.5  # a prompted recording starts this long after the prompt (human reaction time)
ANNOUNCE_S = 0.1  # while the stream is lost, "stream_lost" goes out this often


def build_parser():
    p = service_parser("sleevelink sleeve", "edge sleeve agent: EMG + IMU -> on-device gesture decisions")
    p.add_argument("--source", default="sim",
                   help="sim | dataset:PATH | mcap:PATH | lsl:type=EMG | lsl:name=NAME | "
                        "brainflow:BOARD[,serial_port=...,mac_address=...]")
    p.add_argument("--imu-source", help="lsl:type=IMU: arm angles from a second LSL stream")
    p.add_argument("--model", type=Path, help="a model file (from `dataset train` or calibration) to use")
    p.add_argument("--vocabulary", default="biosleeve16",
                   help="live sources without a model: the gestures to calibrate (biosleeve16, myo8 or a YAML file)")
    p.add_argument("--resolve-timeout", type=float, default=10.0, help="lsl: seconds to wait for the stream")
    p.add_argument("--lsl-out", action="store_true",
                   help="also send decisions and feedback cues as LSL streams (for LabRecorder, haptic drivers)")
    p.add_argument("--script", help="operator script (YAML) for the simulated sleeve")
    p.add_argument("--model-dir", type=Path, default=None, help=f"default {model_store.default_dir()}")
    p.add_argument("--recalibrate", action="store_true",
                   help="calibrate from the script (sim) or training split (dataset) even if a model is stored")
    p.add_argument("--emg-every", type=int, default=EMG_EVERY, metavar="N",
                   help=f"publish EMG once per N blocks, their samples joined (none dropped; a gap ends a "
                        f"batch early); 0 switches EMG off (default {EMG_EVERY})")
    p.add_argument("--speed", type=float, default=1.0, help="1 = real time; N = N times faster; 0 = as fast as possible")
    p.add_argument("--fs", type=float, default=1000.0, help="sim sample rate, Hz")
    p.add_argument("--channels", type=int, default=16, help="sim EMG channels")
    p.add_argument("--no-nuisances", action="store_true", help="sim: no noise, hum, artefacts, fatigue, shift or drift")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--haptic-out", metavar="PATH", default=None,
                   help="vibration cues as 'VIB <pwm> <ms> <seq>' lines to a motor driver: - (stdout), a file "
                        "or a serial device (docs/sleeve_edge.md)")
    p.add_argument("--pitch-bins", type=int, default=0, help="forearm pitch bins (seed 000 §III); 0 = off")
    p.add_argument("--pitch-edges", type=pitch_edges, default=(), metavar="DEG[,DEG...]",
                   help="pitch bins at these edges instead, e.g. -60 (seed 000's c15 split)")
    # 5 ms divides the default window (240 ms) and step (25 ms), so every window ends exactly at
    # a block's last sample and its decision goes out as that block arrives, not up to a block later
    p.add_argument("--block-ms", type=float, default=5.0, help="sim / dataset block length")
    p.add_argument("--once", action="store_true", help="dataset / mcap: play once instead of looping")
    return p


def _sim(args, _arg):
    sc = scripts.load(args.script) if args.script else scripts.default_script()
    nz = Nuisances.off() if args.no_nuisances else Nuisances()
    return SimSource(sc, args.fs, args.channels, args.block_ms, nz, args.seed)


def _lsl(args, arg):
    from .sources.lsl import LslSource  # pylsl loads liblsl: only when asked for

    return LslSource(arg, args.imu_source, args.resolve_timeout)


def _brainflow(args, arg):
    from .sources.brainflow import BrainFlowSource

    return BrainFlowSource(arg)


# kind -> (needs an argument, factory)
SOURCES = {
    "sim": (False, _sim),
    "dataset": (True, lambda args, arg: SessionSource(open_dataset(arg), args.block_ms, loop=not args.once)),
    "mcap": (True, lambda args, arg: McapSource(arg, None, loop=not args.once)),
    "lsl": (True, _lsl),
    "brainflow": (True, _brainflow),
}


def pitch_edges(text: str) -> tuple[float, ...]:
    try:
        return parse_edges(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def make_source(args) -> Source:
    kind, _, arg = args.source.partition(":")
    if kind not in SOURCES or (SOURCES[kind][0] and not arg):
        raise ValueError(f"--source {args.source!r}: expected sim, dataset:PATH, mcap:PATH, lsl:PROP=VALUE "
                         "or brainflow:BOARD")
    if args.imu_source and kind != "lsl":
        raise ValueError("--imu-source: only with an lsl: source")
    return SOURCES[kind][1](args, arg)


def compatible(model, source) -> bool:
    return (model.settings in PRESETS and model.n_channels == source.n_channels
            and abs(model.fs - source.fs) < 1e-6 and model.class_names == tuple(source.class_names or model.class_names))


def mismatch(model, source, what: str) -> str | None:
    """Why this model cannot decide on this source's stream, or None."""
    if model.n_channels != source.n_channels or abs(model.fs - source.fs) > 1e-6 * max(model.fs, 1.0):
        return (f"{what}: trained for {model.n_channels} channels at {model.fs:g} Hz; the source streams "
                f"{source.n_channels} channels at {source.fs:g} Hz")
    if source.class_names and tuple(source.class_names) != model.class_names:
        return f"{what}: classes {', '.join(model.class_names)}; the source's are {', '.join(source.class_names)}"
    return None


class SleeveShell:
    def __init__(self, agent, source, args):
        self.agent, self.source, self.args = agent, source, args
        k = agent.keys
        self.pub_emg = agent.publisher(k.sleeve_emg(agent.id))
        self.pub_emg_filtered = agent.publisher(k.sleeve_emg_filtered(agent.id))
        self.filter = StreamingFilter(source.fs, source.n_channels, DEFAULTS.filter)  # the filtered stream's
        self.pub_imu = agent.publisher(k.sleeve_imu(agent.id))
        self.pub_gesture = agent.publisher(k.sleeve_gesture(agent.id))
        self.emg_batch = EmgBatch(args.emg_every)
        self.model_path = (args.model_dir or model_store.default_dir()) / agent.id
        self.core: EdgeCore | None = None
        self.calibration = "none"
        self.samples = 0
        self.blocks = 0
        self.drops = Counter()
        self.started = time.monotonic()
        self.recording: dict | None = None
        self.recorded: list[tuple[np.ndarray, int]] = []
        self.names = tuple(source.class_names)
        if not self.names and getattr(source, "live", False):
            self.names = load_vocabulary(args.vocabulary).names
        self.feedback = Counter()
        self.last_feedback = ""
        self.haptic: HapticOut | None = None  # main() opens --haptic-out
        self.warnings_seen = 0
        self.health = StreamHealth(source.fs, source.n_channels)
        self.rejected = Counter()
        self.next_t_ns: int | None = None
        self.behind_ms = self.behind_max_ms = 0.0  # a paced source behind its sample clock (status)
        self.last_announce_ns = 0
        self.lsl_out = None
        if args.lsl_out:
            from .lsl_out import LslOut  # pylsl loads liblsl: only when asked for

            self.lsl_out = LslOut(agent.id)

    # -- model -------------------------------------------------------------
    def load_or_calibrate(self) -> None:
        if self.args.recalibrate:
            self.calibrate_from_source()
            return
        try:
            model = model_store.load(self.model_path)
            if compatible(model, self.source):
                self.use(model, "loaded")
                return
            self.agent.log.info("stored model %s is for other settings or another source", self.model_path)
        except model_store.ModelError as e:
            self.agent.log.info("no stored model: %s", e)
        self.calibrate_from_source()

    def calibrate_from_source(self) -> None:
        """From the data the source carries (the sim's script, a session's training split), if any."""
        found = self.source.training_parts()
        if found is None:
            return
        parts, how = found
        model = calibrate(parts, self.source.fs, self.names, DEFAULTS, model_store.new_model_id(self.agent.id))
        model_store.save(model, self.model_path)
        self.use(model, how)

    def use(self, model, how: str) -> None:
        self.core = EdgeCore(model, self.args.pitch_bins, pitch_edges=self.args.pitch_edges)
        self.filter = StreamingFilter(model.fs, model.n_channels, model.settings.filter)
        self.names = model.class_names if getattr(self.source, "live", False) else (self.names or model.class_names)
        self.calibration = how
        self.agent.log.info("model %s (%s): cv accuracy %s", model.model_id, how, model.report.get("cv_accuracy"))
        # the interpreter's grasp takes its channels from the report's emg_levels; the recorder keeps it
        self.agent.session.put(self.agent.keys.sleeve_calibration_report(self.agent.id), json.dumps(self.report()))

    def report(self) -> dict:
        """The model in use: its id, how it came, its settings and stream, and its calibration report."""
        m = self.core.model if self.core else None
        return {"model_id": m.model_id, "calibration": self.calibration, "settings": m.settings.to_dict(),
                "source": self.args.source, "fs": m.fs, "channels": m.n_channels, **m.report} if m else {}

    # -- streaming ---------------------------------------------------------
    def run(self) -> None:
        self.started = time.monotonic()  # rates count from the first sample, not from calibration
        try:
            (self.run_live if getattr(self.source, "live", False) else self.run_paced)()
        finally:  # a batch still filling when the stream ends or the agent stops goes out too
            for batch in self.emg_batch.flush():
                self.agent.guarded(self.put_emg, batch, what="emg flush", lock=False)

    def run_paced(self) -> None:
        speed = self.args.speed
        fs = self.source.fs
        t_start = time.time_ns()
        k = 0
        first_rec_t = None
        for block in self.source.blocks():
            if self.agent.stopping:
                return
            n = len(block.samples)
            if block.t_ns is not None:  # a recording: keep its own timing
                first_rec_t = block.t_ns if first_rec_t is None else first_rec_t
                due = (block.t_ns - first_rec_t) / 1e9
                t_first = block.t_ns
            else:
                due = (k + n - 1) / fs  # the block's last sample is taken at this time
                t_first = None
            if speed > 0:
                wait = t_start / 1e9 + due / speed - time.time()
                self.behind_ms = max(0.0, -wait * 1e3)  # how late this block is handed over
                self.behind_max_ms = max(self.behind_max_ms, self.behind_ms)
                if wait > 0 and self.agent.wait(wait):
                    return
            if t_first is None:
                # each sample at its own time on the sample clock: stamps never run backwards, and
                # a block handed over late counts its lateness as latency instead of hiding it
                t_first = t_start + int(k * 1e9 / fs)
            with self.agent.lock:
                self.health.step(t_first, block.samples, now_ns())
                self._guard(self.on_block, block, t_first)
                self._note_source_warnings()
            k += n

    def run_live(self) -> None:
        """A live source sets its own pace: blocks as they arrive, an empty one when a poll found nothing."""
        for block in self.source.blocks():
            if self.agent.stopping:
                return
            now = now_ns()
            with self.agent.lock:
                if not len(block.samples):
                    self.health.tick(now)
                    if self.health.lost:
                        self._announce_lost(now)
                    continue
                if self.health.late(block.t_ns, len(block.samples)):
                    continue  # taken before the loss was declared: stale, and not a return
                # stamps never run backwards: a block stamped (by jitter) before the last one's end follows it
                t_first = block.t_ns if self.next_t_ns is None else max(block.t_ns, self.next_t_ns)
                self.next_t_ns = t_first + int(round(len(block.samples) * 1e9 / self.source.fs))
                if self.health.step(t_first, block.samples, now):
                    # back after a loss: the filters and the window start afresh on the new samples
                    self.filter.reset()
                    if self.core:
                        self.core = EdgeCore(self.core.model, self.args.pitch_bins, pitch_edges=self.args.pitch_edges)
                self._guard(self.on_block, block, t_first)
                self._note_source_warnings()

    @property
    def rest_name(self) -> str:
        """The rest class: the model's once there is one, else the vocabulary's."""
        names = self.core.model.class_names if self.core else self.names
        return names[self.core.rest_index if self.core else rest_index(names)]

    def _announce_lost(self, now: int) -> None:
        if now - self.last_announce_ns < ANNOUNCE_S * 1e9:
            return
        self.last_announce_ns = now
        m = self.core.model if self.core else None
        rest = self.rest_name
        d = GestureDecision(t_ns=now, class_name=rest, class_index=self.names.index(rest) if rest in self.names else 0,
                            confidence=0.0, rejected=True, reason="stream_lost",
                            window_ms=m.settings.window_ms if m else DEFAULTS.window_ms,
                            model_id=m.model_id if m else "")
        self.rejected["stream_lost"] += 1
        self.publish(d)

    def publish(self, d: GestureDecision) -> None:
        self.pub_gesture.put(d)
        if self.lsl_out:
            self.lsl_out.decision(d)

    def _note_source_warnings(self) -> None:
        ws = self.source.warnings
        while ws and self.warnings_seen < len(ws):
            self.agent.last_error = ws[self.warnings_seen]
            self.agent.rlog.warning("source", f"source: {ws[self.warnings_seen]}")
            self.drops["source"] += 1
            self.warnings_seen += 1

    def on_feedback(self, msg, _key) -> None:
        """Cues from the interpreter: counted, and vibrations out to the motor driver (--haptic-out)."""
        self.feedback[msg.cue] += 1
        self.last_feedback = msg.text
        if self.lsl_out:
            self.lsl_out.feedback(msg, now_ns())
        if self.haptic is not None:
            self.haptic.send(msg)

    def _guard(self, fn, *a) -> None:
        e = self.agent.guarded(fn, *a, what="block", lock=False)  # a bad block never stops the stream
        if e is not None:
            self.drops[type(e).__name__] += 1

    def on_block(self, block, t_first: int) -> None:
        fs = self.source.fs
        emg = EmgBlock(t_ns=t_first, fs=fs, samples=block.samples.astype(np.float32), label=block.label)
        self.samples += len(block.samples)
        self.blocks += 1
        imus = []
        for off, fa, ua in block.imu:
            try:
                imu = ImuSample(t_ns=t_first + int(off * 1e9 / fs), forearm=fa, upper_arm=ua)
                ImuSample.from_wire(imu.to_wire())  # range-checks the angles
            except ValueError as e:
                self.drops["imu_out_of_range"] += 1
                self.agent.rlog.warning("imu", f"imu sample dropped: {e}")
                continue
            imus.append(imu)
            if self.core:
                self.core.step(imu)
        # the control path first: the decisions leave before the block's telemetry (protocol/qos.py)
        if self.core:
            for d in self.core.step(emg):
                reasons = self.health.reasons(d.t_ns)
                if reasons:  # a dead electrode, a gap, a drifting clock: never a command
                    d.rejected, d.reason = True, reasons[0]
                    self.rejected[reasons[0].split(":")[0]] += 1
                self.publish(d)
        for batch in self.emg_batch.add(emg):
            self.put_emg(batch)
        for imu in imus:
            self.pub_imu.put(imu)
        if self.recording is not None:
            self._record(block)

    def put_emg(self, batch: EmgBlock) -> None:
        """The raw batch, then the same samples through the sleeve's filter (seed 001's grasp reads those)."""
        self.pub_emg.put(batch)
        self.pub_emg_filtered.put(EmgBlock(t_ns=batch.t_ns, fs=batch.fs, label=batch.label,
                                           samples=self.filter(batch.samples).astype(np.float32)))

    # -- calibration over Zenoh --------------------------------------------
    def _record(self, block) -> None:
        r = self.recording
        x = block.samples
        if r["skip"] > 0:  # the operator's reaction to the prompt
            cut = min(r["skip"], len(x))
            r["skip"] -= cut
            x = x[cut:]
        r["chunks"].append(x)
        r["have"] += len(x)
        if r["have"] >= r["need"]:
            self.recorded.append((np.concatenate(r["chunks"])[: r["need"]], r["label"]))
            self.recording = None

    def on_calibration(self, query) -> None:
        try:
            req = json.loads(query.payload.to_bytes().decode() if query.payload else "{}")
            if not isinstance(req, dict):
                raise ValueError("expected a JSON map")
            reply = self.calibration_action(req)
        except (ValueError, KeyError, LoadError) as e:
            reply = {"ok": False, "error": f"{type(e).__name__}: {e}"}
        query.reply(query.key_expr, json.dumps(reply))

    def calibration_action(self, req: dict) -> dict:
        action = req.get("action", "status")
        if action == "start":
            self.recorded, self.recording = [], None
            return {"ok": True, "gestures": list(self.names), "rest": self.rest_name, "reaction_s": REACTION_S}
        if action == "record":
            name, secs = str(req["gesture"]), float(req.get("seconds", 6.0))
            if name not in self.names:
                raise ValueError(f"gesture {name!r} is not one of {', '.join(self.names)}")
            if not 0 < secs <= 600:
                raise ValueError(f"seconds {secs} must be in (0, 600]")
            label = self.names.index(name)
            self.source.perform(label, REACTION_S + secs + 0.5)  # the sim performs; a person is prompted
            self.recording = {"label": label, "need": int(secs * self.source.fs), "have": 0, "chunks": [],
                              "skip": int(REACTION_S * self.source.fs)}
            return {"ok": True, "recording": name, "seconds": secs, "reaction_s": REACTION_S}
        if action == "perform":  # drive the simulated operator live (a demo without a person)
            name, secs = str(req["gesture"]), float(req.get("seconds", 2.0))
            if name not in self.names:
                raise ValueError(f"gesture {name!r} is not one of {', '.join(self.names)}")
            if not self.source.perform(self.names.index(name), secs):
                raise ValueError(f"perform drives the simulated sleeve only, not a {self.source.kind} source")
            return {"ok": True, "performing": name, "seconds": secs}
        if action == "report":  # the model in use and its calibration report (emg_levels among it)
            return {"ok": True, "report": self.report()}
        if action == "status":
            r = self.recording
            return {"ok": True, "recording": r is not None, "progress": (r["have"] / r["need"]) if r else 1.0,
                    "recorded": [self.names[label] for _, label in self.recorded], "calibration": self.calibration}
        if action == "train":
            if len({label for _, label in self.recorded}) < 2:
                raise ValueError("record at least two gestures before training")
            s = defaults_for(bool(req.get("one_shot")), bool(req.get("adapt"))).with_(classifier=req.get("classifier"))
            history = self.model_path.with_name(self.model_path.name + ".sessions")
            model_id = model_store.new_model_id(self.agent.id)
            if req.get("adapt"):  # a returning user: the earlier calibrations and these few recordings
                earlier = load_recordings(history, self.source.fs, self.source.n_channels, self.names)
                if not earlier:
                    raise ValueError(f"no earlier calibration of this sleeve in {history} to adapt from")
                model = calibrate_adapted(self.recorded, earlier, self.source.fs, self.names, s, model_id)
            else:
                model = calibrate(self.recorded, self.source.fs, self.names, s, model_id)
            save_recordings(history, model_id, self.recorded, self.source.fs, self.names)
            model_store.save(model, self.model_path)
            self.use(model, "operator")
            return {"ok": True, "model_id": model.model_id, "report": model.report, "path": str(self.model_path)}
        raise ValueError(f"action {action!r}: expected start, record, perform, status, report or train")

    def status(self) -> dict:
        up = max(time.monotonic() - self.started, 1e-9)
        m = self.core.model if self.core else None
        return {
            "source": self.args.source, "fs": self.source.fs, "channels": self.source.n_channels,
            "samples": self.samples, "sample_rate_hz": round(self.samples / up, 1),
            "decisions": self.core.decisions if self.core else 0,
            "decision_rate_hz": round((self.core.decisions if self.core else 0) / up, 2),
            "model_id": m.model_id if m else "", "calibration": self.calibration,
            "cv_accuracy": m.report.get("cv_accuracy") if m else None,
            "settings": m.settings.to_dict() if m else DEFAULTS.to_dict(),
            "decisions_per_class": dict(self.core.per_class) if self.core else {},
            "drops": dict(self.drops), "emg_every": self.args.emg_every,
            "behind_sample_clock_ms": {"now": round(self.behind_ms, 1), "max": round(self.behind_max_ms, 1)},
            "feedback": dict(self.feedback), "last_feedback": self.last_feedback,
            "health": self.health.status(), "rejected": dict(self.rejected),
            "waiting_for_calibration": self.core is None,
            "source_info": self.source.describe() if hasattr(self.source, "describe") else {},
            "lsl_out": self.lsl_out.sent if self.lsl_out else None,
            "haptic": self.haptic.status() if self.haptic else None,
        }


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        load_vocabulary(args.vocabulary)  # a bad --vocabulary is one line before anything opens
        EmgBatch(args.emg_every)          # ... and so is a bad --emg-every
        model = model_store.load(args.model) if args.model else None
        source = make_source(args)
        why = model and mismatch(model, source, str(args.model.with_suffix(".json")))
        if why:
            getattr(source, "close", lambda: None)()  # a board opened for nothing is released
            raise model_store.ModelError(why)
    except (ValueError, LoadError, scripts.ScriptError) as e:  # ModelError is a ValueError
        print(f"sleevelink sleeve: {e}", file=sys.stderr)
        return 2
    try:
        haptic = HapticOut.open(args.haptic_out) if args.haptic_out else None
    except OSError as e:
        print(f"sleevelink sleeve: --haptic-out {args.haptic_out}: {e.strerror}", file=sys.stderr)
        return 2
    agent = open_agent("sleeve", args)
    shell = SleeveShell(agent, source, args)
    shell.haptic = haptic
    agent.status_extra = shell.status
    if model is not None:
        shell.use(model, f"from {args.model}")
    else:
        shell.load_or_calibrate()
    agent.queryable(agent.keys.sleeve_calibration(agent.id), shell.on_calibration)
    agent.subscribe(agent.keys.sleeve_feedback(agent.id), Feedback, shell.on_feedback)
    threading.Thread(target=shell.run, name="sleeve-source", daemon=True).start()
    return agent.run_forever()
