"""`sleevelink replay FILE`: republish a recording so downstream agents see it as live data.

Messages go out in log-time order with their recorded spacing divided by
``--speed``, or back to back with ``--speed max``. Publishers use congestion
control BLOCK, so "as fast as possible" never drops: it goes as fast as the
subscribers take it. Payloads are the recorded bytes; ``--restamp`` shifts
``t_ns`` (and ``decision_t_ns``) so that stale-command guards see fresh times.
"""

from __future__ import annotations

import sys
import time

import msgpack
import zenoh
from tqdm import tqdm

from protocol.keys import Keys, check_id
from runtime.agent import Agent
from runtime.service import open_agent, service_parser

from .mcap_read import Recording, RecordingError

RESTAMPED = ("t_ns", "decision_t_ns")


class Remap:
    """Key rewriting: the recorded namespace -> ours, then each OLD=NEW.

    OLD without '/' is an id: every key chunk equal to it becomes NEW
    (``--remap s1=s2`` plays sleeve s1 as sleeve s2). OLD with '/' is a key
    prefix after the namespace (``--remap robot/arm1=robot/arm2``).
    """

    def __init__(self, recorded_ns: str, namespace: str, pairs: list[str]):
        self.recorded_ns = recorded_ns
        self.namespace = namespace
        self.ids: dict[str, str] = {}
        self.prefixes: list[tuple[str, str]] = []
        for pair in pairs:
            old, sep, new = pair.partition("=")
            if not sep or not old or not new:
                raise ValueError(f"--remap {pair!r}: expected OLD=NEW")
            if "/" in old:
                self.prefixes.append((old.strip("/"), new.strip("/")))
            else:
                self.ids[check_id(old, "--remap OLD")] = check_id(new, "--remap NEW")

    def __call__(self, key: str) -> str:
        rest = key[len(self.recorded_ns) + 1:] if key.startswith(self.recorded_ns + "/") else key
        for old, new in self.prefixes:
            if rest == old or rest.startswith(old + "/"):
                rest = new + rest[len(old):]
        if self.ids:
            rest = "/".join(self.ids.get(c, c) for c in rest.split("/"))
        return f"{self.namespace}/{rest}"


def restamp(data: bytes, offset_ns: int) -> bytes:
    try:
        m = msgpack.unpackb(data, raw=False)
    except Exception:  # not msgpack: sent as recorded
        return data
    if not isinstance(m, dict):
        return data
    for f in RESTAMPED:
        if isinstance(m.get(f), int) and m[f] > 0:
            m[f] += offset_ns
    return msgpack.packb(m, use_bin_type=True)


def parse_speed(text: str) -> float | None:
    """None means as fast as possible."""
    if text == "max":
        return None
    try:
        v = float(text)
    except ValueError:
        v = -1.0
    if not v > 0:
        raise ValueError(f"--speed {text!r}: expected a positive number or 'max'")
    return v


class Player:
    def __init__(self, agent: Agent, rec: Recording, topics: list[str], remap: Remap,
                 speed: float | None, restamp_times: bool):
        self.agent = agent
        self.rec = rec
        self.topics = topics
        self.remap = remap
        self.speed = speed
        self.restamp = restamp_times
        self.sent = 0
        self.passes = 0
        self.realtime_factor = 0.0
        cc = zenoh.CongestionControl.BLOCK
        self.pubs = {t: agent.session.declare_publisher(remap(t), congestion_control=cc,
                                                        express=speed is not None)
                     for t in topics}

    def wait_for_subscribers(self, timeout_s: float) -> None:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and not any(p.matching_status.matching for p in self.pubs.values()):
            time.sleep(0.02)

    def play_once(self) -> bool:
        """One pass over the file; False if stopped early."""
        total = sum(self.rec.summary.statistics.channel_message_counts.get(cid, 0)
                    for cid, ch in self.rec.channels.items() if ch.topic in self.topics)
        bar = tqdm(total=total, unit="msg", file=sys.stderr, desc="replay", mininterval=0.5)
        first_log = None
        wall0 = time.monotonic()
        offset = 0
        last_log = 0
        for ch, m in self.rec.messages(self.topics):
            if first_log is None:
                first_log, offset = m.log_time, time.time_ns() - m.log_time
            if self.speed is not None:
                delay = (m.log_time - first_log) / 1e9 / self.speed - (time.monotonic() - wall0)
                if delay > 0 and self.agent.wait(delay):
                    bar.close()
                    return False
            elif self.agent.stopping:
                bar.close()
                return False
            self.pubs[ch.topic].put(restamp(m.data, offset) if self.restamp else m.data)
            self.sent += 1
            last_log = m.log_time
            bar.update()
        bar.close()
        elapsed = time.monotonic() - wall0
        if first_log is not None and elapsed > 0:
            self.realtime_factor = (last_log - first_log) / 1e9 / elapsed
        self.passes += 1
        return True

    def status(self) -> dict:
        return {"file": self.rec.path, "sent": self.sent, "passes": self.passes,
                "speed": self.speed or "max", "realtime_factor": round(self.realtime_factor, 2)}


def build_parser():
    p = service_parser("sleevelink replay", "republish an MCAP recording as live data", default_id="replay")
    p.add_argument("file", help="a finished .mcap recording")
    p.add_argument("--speed", default="1.0", help="1.0 = recorded timing, 2 = twice as fast, max = no waits")
    p.add_argument("--keys", action="append", metavar="KEYEXPR", help="only these recorded keys (repeatable)")
    p.add_argument("--loop", action="store_true", help="start again at the end, until stopped")
    p.add_argument("--remap", action="append", default=[], metavar="OLD=NEW",
                   help="play an id (or a key prefix) under another one, repeatable")
    p.add_argument("--restamp", action="store_true", help="shift t_ns to the replay's clock")
    p.add_argument("--wait-s", type=float, default=1.0,
                   help="wait this long at most for a subscriber before the first message")
    return p


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    try:
        speed = parse_speed(args.speed)
        rec = Recording(args.file)
    except (ValueError, RecordingError) as e:
        print(f"sleevelink replay: {e}", file=sys.stderr)
        return 2
    with rec:
        recorded_ns = rec.metadata().get("recorder", {}).get("namespace", Keys().namespace)
        try:
            remap = Remap(recorded_ns, args.namespace, args.remap)
            topics = rec.topics(args.keys)
        except ValueError as e:
            print(f"sleevelink replay: {e}", file=sys.stderr)
            return 2
        if not topics:
            print(f"sleevelink replay: {args.file}: no recorded key matches {args.keys}", file=sys.stderr)
            return 2
        agent = open_agent("replay", args)
        player = Player(agent, rec, topics, remap, speed, args.restamp)
        agent.status_extra = player.status
        agent.install_signal_handlers()
        agent.state = "replaying"
        try:
            player.wait_for_subscribers(args.wait_s)
            try:
                while player.play_once() and args.loop:
                    pass
            except RecordingError as e:
                print(f"sleevelink replay: {e}", file=sys.stderr)
                return 2
            time.sleep(0.2)  # let the last samples leave before the session closes
            print(f"replayed {player.sent} messages, {player.realtime_factor:.1f}x real time", file=sys.stderr)
        finally:
            agent.close()
    return 0
