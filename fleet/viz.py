"""`sleevelink viz FILE.mcap [-o FILE.rrd | --spawn] [--live]`: a recording as a rerun recording.

What goes where (entity paths):
- ``sleeve/<id>/emg``: every EMG channel as a time series (one series per channel),
  ``sleeve/<id>/emg_std``: each block's per-channel standard deviation (the feature of seed 000 §III);
- ``sleeve/<id>/gesture/*``: class index, confidence, force rho and rho_norm (seed 000 eq. 1), and
  a text log of each change of decision;
- ``sleeve/<id>/forearm``, ``sleeve/<id>/upper_arm``: roll, pitch, yaw in degrees;
- ``field/sleeve/<id>/pointing``: the pointing ray, from the operator's shoulder along the
  forearm's pitch and yaw (field frame: x forward, z up);
- ``world/<robot>/base``: each robot's pose as a 3D transform, ``robot/<id>/joints`` its joints,
  ``world/<robot>/objects``: the objects it perceives, as boxes;
- ``robot/<id>/events``, ``robot/<id>/cmd``, ``interpreter/<id>``, ``estop``, ``feedback``: text logs.
Timelines: ``log_time`` (receive) and ``source_time`` (the message's t_ns).

The default blueprint (``default_blueprint``) lays out an EMG plot per sleeve, the
gesture / state timeline (class, confidence, force beside the decision and
interpreter-state log), the 3-D world with robots, objects and the pointing ray,
and the event log. Converting a file batches every scalar series and sends it
with ``send_columns`` (one call per entity and batch, not one ``log`` per
sample); live traffic is logged as it comes.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import defaultdict

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from tqdm import tqdm

from protocol.frames import direction
from protocol.keys import CALIBRATION, Keys, parse_key
from protocol.messages import (
    EmgBlock,
    Estop,
    Feedback,
    GestureDecision,
    ImuSample,
    InterpreterState,
    Perception,
    RobotCommand,
    RobotEvent,
    RobotState,
    decode,
)
from protocol.schema import ProtocolError

from .mcap_read import Recording, RecordingError

SHOULDER = (0.0, 0.0, 1.4)  # m, a standing operator's shoulder in the field frame
RAY_M = 3.0
WARN_EVENTS = ("guard_tripped", "deadman", "estop", "procedure_failed", "goal_failed", "cmd_rejected")
BATCH_ROWS = 10_000  # a scalar series is sent once this many rows wait (file conversion)


def default_blueprint(sleeves: list[str]) -> rrb.Blueprint:
    """EMG per sleeve, gesture / state timeline, the 3-D world, the event log.

    Without sleeve ids (live: not known in advance) one EMG and one gesture view cover all."""
    emg = [rrb.TimeSeriesView(name=f"EMG {sid}", origin=f"/sleeve/{sid}/emg") for sid in sleeves] or [
        rrb.TimeSeriesView(name="EMG", origin="/sleeve", contents="+ /sleeve/**")]
    gesture_series = [f"+ /sleeve/{sid}/gesture/**" for sid in sleeves] or ["+ /sleeve/**"]
    timeline = rrb.Vertical(
        rrb.TimeSeriesView(name="gesture: class, confidence, force", origin="/sleeve",
                           contents=[*gesture_series, *(f"- /sleeve/{sid}/gesture/decision" for sid in sleeves)]),
        rrb.TextLogView(name="gesture / state timeline", origin="/",
                        contents=["+ /interpreter/**", *(f"+ /sleeve/{sid}/gesture/decision" for sid in sleeves)]))
    world = rrb.Spatial3DView(name="world", origin="/", contents=["+ /world/**", "+ /field/**"])
    events = rrb.TextLogView(name="events", origin="/",
                             contents=["+ /robot/**", "+ /estop", *(f"+ /sleeve/{sid}/feedback" for sid in sleeves)])
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(*emg), timeline, rrb.Vertical(world, events), column_shares=[2, 2, 3]),
        collapse_panels=False)


def sleeves_in(topics: list[str], namespace: str) -> list[str]:
    keys = Keys(namespace)
    return sorted({p.id for p in map(keys.parse, topics) if p is not None and p.kind == "sleeve"})


class ScalarBatches:
    """Scalar rows per entity, sent with ``send_columns`` (both timelines) when flushed."""

    def __init__(self, stream: rr.RecordingStream):
        self.rr = stream
        self.rows: dict[str, tuple[list[int], list[int], list]] = {}
        self.sent_calls = 0

    def add(self, path: str, values, log_ns: int, src_ns: int) -> None:
        vals = np.atleast_1d(np.asarray(values, dtype=np.float64))
        rows = self.rows.get(path)
        if rows is not None and rows[2] and len(rows[2][0]) != len(vals):
            self.flush(path)  # a series whose width changed: send what it had first
            rows = None
        if rows is None:
            rows = self.rows[path] = ([], [], [])
        rows[0].append(log_ns)
        rows[1].append(src_ns)
        rows[2].append(vals)
        if len(rows[0]) >= BATCH_ROWS:
            self.flush(path)

    def flush(self, path: str | None = None) -> None:
        for p in [path] if path is not None else list(self.rows):
            log_t, src_t, vals = self.rows.pop(p, ([], [], []))
            if not log_t:
                continue
            self.rr.send_columns(
                p, indexes=[rr.TimeColumn("log_time", timestamp=np.asarray(log_t, "datetime64[ns]")),
                            rr.TimeColumn("source_time", timestamp=np.asarray(src_t, "datetime64[ns]"))],
                columns=rr.Scalars.columns(scalars=np.stack(vals)))
            self.sent_calls += 1


def _ts(ns: int) -> np.datetime64:
    return np.datetime64(int(ns), "ns")


def rpy_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the ZYX rotation roll, pitch, yaw (rad)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


class Visualizer:
    """Decodes each recorded message and logs it to a rerun recording stream."""

    def __init__(self, stream: rr.RecordingStream, keys: Keys, batch: bool = False):
        self.rr = stream
        self.keys = keys
        self.batches = ScalarBatches(stream) if batch else None
        self._now = (0, 0)
        self.logged = 0
        self.skipped: dict[str, int] = defaultdict(int)
        self._last_class: dict[str, str] = {}
        self._last_state: dict[str, tuple] = {}
        self._robots: set[str] = set()

    def feed(self, topic: str, data: bytes, log_ns: int) -> None:
        parts = parse_key(topic)
        if parts is not None and parts.stream == CALIBRATION:
            self._time(log_ns, log_ns)
            self.rr.log(f"sleeve/{parts.id}/calibration", rr.TextLog(data.decode("utf-8", "replace")[:4000]))
            self.logged += 1
            return
        try:
            msg = decode(data)
        except ProtocolError:
            self.skipped[topic] += 1
            return
        owner = parts.id if parts is not None else ""
        self._time(log_ns, msg.t_ns)
        handler = getattr(self, f"_{msg.TYPE}", None)
        if handler is None:
            self.skipped[topic] += 1
            return
        handler(owner, msg, log_ns)
        self.logged += 1

    def _time(self, log_ns: int, t_ns: int) -> None:
        self._now = (log_ns, t_ns or log_ns)
        self.rr.set_time("log_time", timestamp=_ts(log_ns))
        self.rr.set_time("source_time", timestamp=_ts(t_ns or log_ns))

    def _scalars(self, path: str, values) -> None:
        if self.batches is not None:
            self.batches.add(path, values, *self._now)
        else:
            self.rr.log(path, rr.Scalars(values))

    def flush(self) -> None:
        if self.batches is not None:
            self.batches.flush()

    # -- sleeve -------------------------------------------------------------
    def _emg(self, sid: str, m: EmgBlock, log_ns: int) -> None:
        x = np.asarray(m.samples, dtype=np.float64)
        if not len(x):
            return
        t = m.t_ns + (np.arange(len(x)) * (1e9 / m.fs)).astype(np.int64)
        lag = log_ns - m.t_ns  # samples arrive this much after they were taken
        self.rr.send_columns(
            f"sleeve/{sid}/emg",
            indexes=[rr.TimeColumn("source_time", timestamp=t.astype("datetime64[ns]")),
                     rr.TimeColumn("log_time", timestamp=(t + lag).astype("datetime64[ns]"))],
            columns=rr.Scalars.columns(scalars=x))
        self._scalars(f"sleeve/{sid}/emg_std", x.std(axis=0))

    def _imu(self, sid: str, m: ImuSample, _log_ns: int) -> None:
        self._scalars(f"sleeve/{sid}/forearm", m.forearm)
        self._scalars(f"sleeve/{sid}/upper_arm", m.upper_arm)
        d = direction(m.forearm[1], m.forearm[2])
        self.rr.log(f"field/sleeve/{sid}/pointing",
                    rr.Arrows3D(origins=[SHOULDER], vectors=[RAY_M * d], labels=[sid]))

    def _gesture(self, sid: str, m: GestureDecision, _log_ns: int) -> None:
        base = f"sleeve/{sid}/gesture"
        self._scalars(f"{base}/class_index", m.class_index)
        self._scalars(f"{base}/confidence", m.confidence)
        self._scalars(f"{base}/rho", m.rho)
        self._scalars(f"{base}/rho_norm", m.rho_norm)
        label = "rejected" if m.rejected else m.class_name
        if self._last_class.get(sid) != label:
            self._last_class[sid] = label
            self.rr.log(f"{base}/decision", rr.TextLog(f"{label} (confidence {m.confidence:.2f}, "
                                                      f"force {m.rho_norm:.2f})"))

    def _feedback(self, sid: str, m: Feedback, _log_ns: int) -> None:
        self.rr.log(f"sleeve/{sid}/feedback", rr.TextLog(f"{m.cue} {m.intensity:.2f}: {m.text}"))

    # -- interpreter ----------------------------------------------------------
    def _interpreter_state(self, iid: str, m: InterpreterState, _log_ns: int) -> None:
        now = (m.command_set, m.selected_robot, m.fsm_state)
        if self._last_state.get(iid) != now:
            self._last_state[iid] = now
            self.rr.log(f"interpreter/{iid}", rr.TextLog(
                f"command set {m.command_set}, robot {m.selected_robot}, fsm {m.fsm_state or '-'}"))

    # -- robots ---------------------------------------------------------------
    def _robot_cmd(self, rid: str, m: RobotCommand, _log_ns: int) -> None:
        self.rr.log(f"robot/{rid}/cmd", rr.TextLog(f"{m.ctype} {m.name} {json.dumps(m.args, default=list)}"))

    def _robot_state(self, rid: str, m: RobotState, _log_ns: int) -> None:
        x, y, z, roll, pitch, yaw = m.pose
        self.rr.log(f"world/{rid}/base", rr.Transform3D(translation=[x, y, z],
                                                        quaternion=rpy_quaternion(roll, pitch, yaw)))
        if rid not in self._robots:  # the marker moves with the transform: log it once
            self._robots.add(rid)
            self.rr.log(f"world/{rid}/base/origin", rr.Points3D([[0.0, 0.0, 0.0]], labels=[rid], radii=0.03),
                        static=True)
        if m.joints:
            self._scalars(f"robot/{rid}/joints", m.joints)
        self._scalars(f"robot/{rid}/velocity", m.velocity)

    def _perception(self, rid: str, m: Perception, _log_ns: int) -> None:
        objs = m.objects
        self.rr.log(f"world/{rid}/objects", rr.Boxes3D(
            centers=[o["position"] for o in objs] or np.zeros((0, 3)),
            sizes=[o["size"] for o in objs] or np.zeros((0, 3)),
            labels=[f"{o['id']} ({o['cls']})" for o in objs]))

    def _robot_event(self, rid: str, m: RobotEvent, _log_ns: int) -> None:
        level = rr.TextLogLevel.WARN if m.event in WARN_EVENTS else rr.TextLogLevel.INFO
        self.rr.log(f"robot/{rid}/events", rr.TextLog(f"{m.event}: {m.detail}", level=level))

    def _estop(self, _owner: str, m: Estop, _log_ns: int) -> None:
        text = f"{'ENGAGED' if m.engaged else 'cleared'} by {m.source}: {m.reason}"
        self.rr.log("estop", rr.TextLog(text, level=rr.TextLogLevel.ERROR if m.engaged else rr.TextLogLevel.INFO))


def recording_namespace(rec: Recording) -> str:
    return rec.metadata().get("recorder", {}).get("namespace", Keys().namespace)


def from_file(path: str, stream: rr.RecordingStream) -> Visualizer:
    with Recording(path) as rec:
        viz = Visualizer(stream, Keys(recording_namespace(rec)), batch=True)
        for ch, m in tqdm(rec.messages(), total=rec.message_count, unit="msg", file=sys.stderr,
                          desc="viz", mininterval=0.5):
            viz.feed(ch.topic, m.data, m.log_time)
        viz.flush()
    return viz


def live(args, stream: rr.RecordingStream) -> Visualizer:
    """Subscribe to the namespace and log what arrives until Ctrl-C / SIGTERM."""
    import zenoh

    from runtime.service import open_agent
    agent = open_agent("viz", args)
    viz = Visualizer(stream, agent.keys)
    sub = agent.session.declare_subscriber(agent.keys.all(), zenoh.handlers.FifoChannel(1 << 16))
    agent.install_signal_handlers()
    agent.status_extra = lambda: {"logged": viz.logged, "skipped": sum(viz.skipped.values())}
    try:
        while not agent.stopping:
            s = sub.try_recv()
            if s is None:
                time.sleep(0.005)
                continue
            viz.feed(str(s.key_expr), s.payload.to_bytes(), time.time_ns())
    finally:
        agent.close()
    return viz


class SinkError(RuntimeError):
    """The .rrd cannot be written or the viewer cannot be started."""


def open_sink(stream: rr.RecordingStream, out: str | None, blueprint: rrb.Blueprint | None = None) -> None:
    try:
        stream.save(out, default_blueprint=blueprint) if out else stream.spawn(default_blueprint=blueprint)
    except (RuntimeError, OSError) as e:
        raise SinkError(f"{out or 'viewer'}: {str(e).split(', path:')[0]}") from None


def build_parser() -> argparse.ArgumentParser:
    from runtime.session import add_zenoh_args
    p = argparse.ArgumentParser(prog="sleevelink viz", description=__doc__.splitlines()[0])
    p.add_argument("file", nargs="?", help="a finished .mcap recording (not with --live)")
    out = p.add_mutually_exclusive_group(required=True)
    out.add_argument("-o", "--out", metavar="FILE.rrd", help="write a rerun recording")
    out.add_argument("--spawn", action="store_true", help="open the rerun viewer")
    p.add_argument("--live", action="store_true", help="subscribe over Zenoh instead of reading a file")
    p.add_argument("--id", default="viz", help="agent id with --live")
    p.add_argument("--log-level", default=None)
    add_zenoh_args(p)
    return p


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    if bool(args.file) == bool(args.live):
        print("sleevelink viz: give a FILE.mcap or --live (not both)", file=sys.stderr)
        return 2
    stream = rr.RecordingStream("sleevelink")
    try:
        sleeves: list[str] = []
        if args.file:  # a bad file fails here, before an empty .rrd is written
            with Recording(args.file) as rec:
                sleeves = sleeves_in(rec.topics(None), recording_namespace(rec))
        open_sink(stream, args.out, default_blueprint(sleeves))
        viz = from_file(args.file, stream) if args.file else live(args, stream)
    except (RecordingError, SinkError) as e:
        print(f"sleevelink viz: {e}", file=sys.stderr)
        return 2
    finally:
        stream.flush()
    skipped = sum(viz.skipped.values())
    where = args.out or "the viewer"
    print(f"{where}: {viz.logged} messages logged, {skipped} skipped (not protocol messages)", file=sys.stderr)
    return 0
