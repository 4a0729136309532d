"""The agent runtime every service uses.

An :class:`Agent` owns one Zenoh session and gives a service:
- a liveliness token ``<ns>/alive/<kind>/<id>``;
- a status queryable ``<ns>/<kind>/<id>/status`` answering JSON
  (``application/json``) with counts per key, decode errors and the service's
  own fields;
- subscriptions whose callbacks can never kill the agent: a payload that fails
  to decode is counted and logged (rate-limited) and the agent carries on;
- publishers that count what they send, each with its stream's priority, congestion
  control and express flag from the one table in protocol/qos.py;
- a count, per key, of the samples a ``drop`` stream lost on the way (runtime/drops.py);
- periodic timers; and clean shutdown on SIGINT / SIGTERM.

Callbacks and timers run under one lock, so a service's pure core is only ever
stepped from one thread at a time. A subscription declared ``urgent`` (commands,
e-stop) goes first: background work that takes the lock over and over (a robot's
physics loop) calls :meth:`Agent.yield_to_urgent` before each turn, so an urgent
callback waits for at most the one turn in progress, never behind a backlog.
"""

from __future__ import annotations

import gc
import json
import logging
import os
import signal
import socket
import sys
import threading
import time
import traceback
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import zenoh
import zenoh.ext

from protocol import __version__
from protocol.encoding import MEDIA_TYPE, encoding_for
from protocol.keys import Keys, check_id
from protocol.messages import Message, decode, encode
from protocol.qos import StreamQos, qos_of
from protocol.schema import ProtocolError

from .drops import DropCounter
from .logs import RateLimitedLog
from .session import ZenohSettings


def now_ns() -> int:
    return time.time_ns()


def zenoh_qos(q: StreamQos) -> dict[str, Any]:
    """A stream's quality of service as declare_publisher / put keyword arguments."""
    return {"priority": getattr(zenoh.Priority, q.priority.upper()),
            "congestion_control": zenoh.CongestionControl.BLOCK if q.congestion == "block"
            else zenoh.CongestionControl.DROP,
            "express": q.express}


_ENCODINGS: dict[str, zenoh.Encoding] = {}


def zenoh_encoding(type_name: str | None) -> zenoh.Encoding:
    """``application/msgpack;<type>`` (plain ``application/msgpack`` for no type), built once per type."""
    key = type_name or ""
    enc = _ENCODINGS.get(key)
    if enc is None:
        enc = _ENCODINGS[key] = zenoh.Encoding(encoding_for(type_name) if type_name else MEDIA_TYPE)
    return enc


def lower_thread_priority(n: int) -> None:
    """Lower the calling thread's CPU priority by n nice levels (Linux: nice is per thread), so
    that background work in an agent (physics, telemetry) gives way to its callbacks on a busy
    host. Lowering needs no privilege; elsewhere, or for n <= 0, nothing changes."""
    if n <= 0 or not sys.platform.startswith("linux"):
        return
    tid = threading.get_native_id()
    os.setpriority(os.PRIO_PROCESS, tid, min(19, os.getpriority(os.PRIO_PROCESS, tid) + n))


class Publisher:
    def __init__(self, agent: Agent, key: str):
        self.agent = agent
        self.key = key
        self._seq = 0
        self._type = agent.keys.stream_of(key)  # the type the key carries sets the publisher's encoding
        self.qos = qos_of(self._type)
        # sample-miss detection: each sample carries the publisher's own sequence number, so a
        # subscriber that asks (the recorder) learns of every sample lost on the way (zenoh.ext)
        self._pub = zenoh.ext.declare_advanced_publisher(
            agent.session, key, encoding=zenoh_encoding(self._type), **zenoh_qos(self.qos),
            sample_miss_detection=zenoh.ext.MissDetectionConfig())

    def next_seq(self) -> int:
        self._seq += 1
        return self._seq

    def put(self, msg: Message) -> None:
        """Stamp the sequence number (if unset) and send."""
        if msg.seq == 0:
            msg.seq = self.next_seq()
        if msg.TYPE == self._type:
            self._pub.put(encode(msg))
        else:  # a key whose type the contract does not fix: the sample names its own
            self._pub.put(encode(msg), encoding=zenoh_encoding(msg.TYPE))
        self.agent.count_out(self.key)

    def undeclare(self) -> None:
        try:
            self._pub.undeclare()
        except Exception:
            pass


class Agent:
    def __init__(self, kind: str, aid: str, settings: ZenohSettings, namespace: str = "sleevelink"):
        self.kind = kind
        self.id = check_id(aid)
        self.settings = settings
        self.keys = Keys(namespace)
        self.log = logging.getLogger(f"sleevelink.{kind}.{aid}")
        self.rlog = RateLimitedLog(self.log)
        self.lock = threading.RLock()
        self.state = "starting"
        self.started = time.monotonic()
        self.messages_in: dict[str, int] = defaultdict(int)
        self.messages_out: dict[str, int] = defaultdict(int)
        self.decode_errors: dict[str, int] = defaultdict(int)
        self.drops = DropCounter(self.keys)
        self.handler_errors = 0
        self.last_error = ""
        self.status_extra: Callable[[], dict[str, Any]] = lambda: {}
        self.session: zenoh.Session | None = None
        self._decls: list[Any] = []
        self._publishers: list[Publisher] = []
        self._timers: list[threading.Thread] = []
        self._stop = threading.Event()
        self._urgent = 0                         # urgent callbacks waiting for or holding the lock
        self._urgent_count_lock = threading.Lock()
        self._no_urgent = threading.Event()
        self._no_urgent.set()

    # -- life cycle ---------------------------------------------------------
    def open(self) -> Agent:
        self.session = self.settings.open()
        self._decls.append(self.session.liveliness().declare_token(self.keys.alive(self.kind, self.id)))
        self._decls.append(self.session.declare_queryable(self.keys.status(self.kind, self.id), self._on_status))
        self.log.info("up: %s %s (%s)", self.kind, self.id, self.settings.mode)
        return self

    def __enter__(self) -> Agent:
        return self.open() if self.session is None else self

    def __exit__(self, *exc) -> None:
        self.close()

    def stop(self) -> None:
        self._stop.set()

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        return self._stop.wait(timeout)

    def install_signal_handlers(self) -> None:
        def _handler(signum, _frame):
            self.log.info("signal %s: shutting down", signal.Signals(signum).name)
            self._stop.set()
        signal.signal(signal.SIGINT, _handler)
        signal.signal(signal.SIGTERM, _handler)

    def run_forever(self) -> int:
        """Block until SIGINT / SIGTERM or stop(), then close. Returns the exit code."""
        self.install_signal_handlers()
        # what was built at start-up (worlds, models, configs) lives as long as the agent: keep it
        # out of the collector's scans so a collection cannot pause a message callback for long
        gc.collect()
        gc.freeze()
        self.state = "running" if self.state == "starting" else self.state
        while not self._stop.wait(0.2):
            pass
        self.close()
        return 0

    def close(self) -> None:
        if self.session is None:
            return
        self._stop.set()
        self.state = "stopping"
        for t in self._timers:
            t.join(timeout=1.0)
        for p in self._publishers:
            p.undeclare()
        for d in reversed(self._decls):
            try:
                d.undeclare()
            except Exception:
                pass
        try:
            self.session.close()
        except Exception:
            pass
        self.session = None
        self.log.info("down: %s %s", self.kind, self.id)

    # -- messaging ----------------------------------------------------------
    def publisher(self, key: str) -> Publisher:
        """A counting publisher with its stream's QoS (protocol/qos.py)."""
        p = Publisher(self, key)
        self._publishers.append(p)
        return p

    def count_out(self, key: str) -> None:
        self.messages_out[key] += 1

    def subscribe(self, key: str, msg_type: type[Message] | None,
                  handler: Callable[[Message, str], None],
                  wanted: Callable[[], bool] | None = None, urgent: bool = False) -> None:
        """Decode each sample as ``msg_type`` (any known type when None) and call handler(msg, key).

        ``wanted``: when it returns False the sample is counted and dropped undecoded (a bulk
        stream the service only needs in some modes costs nothing in the others).
        ``urgent``: the handler goes before background work waiting for the lock.
        """

        def on_sample(sample: zenoh.Sample) -> None:
            k = str(sample.key_expr)
            self.messages_in[k] += 1
            if wanted is not None and not wanted():
                return
            try:
                msg = decode(sample.payload.to_bytes(), msg_type)
            except ProtocolError as e:
                self.note_decode_error(k, str(e))
                return
            self.drops.note(k, msg.seq)
            if urgent:
                self._guarded_urgent(handler, msg, k)
            else:
                self.guarded(handler, msg, k)

        self._decls.append(self.session.declare_subscriber(key, on_sample))

    def subscribe_raw(self, key: str, handler: Callable[[zenoh.Sample], None]) -> None:
        """Raw samples (the recorder keeps bytes as received)."""

        def on_sample(sample: zenoh.Sample) -> None:
            self.messages_in[str(sample.key_expr)] += 1
            self.guarded(handler, sample)

        self._decls.append(self.session.declare_subscriber(key, on_sample))

    def queryable(self, key: str, handler: Callable[[zenoh.Query], Any]) -> None:
        def on_query(q: zenoh.Query) -> None:
            self.guarded(handler, q)
        self._decls.append(self.session.declare_queryable(key, on_query))

    def every(self, period_s: float, fn: Callable[[], None], name: str = "timer", nice: int = 0) -> None:
        """Call fn every period_s (drift-free) on its own thread, under the agent lock; ``nice``
        lowers that thread's CPU priority (lower_thread_priority): telemetry gives way."""

        def loop() -> None:
            lower_thread_priority(nice)
            nxt = time.monotonic()
            while not self._stop.is_set():
                nxt += period_s
                self.guarded(fn)
                delay = nxt - time.monotonic()
                if delay < -period_s:  # fell far behind: do not try to catch up
                    nxt = time.monotonic()
                    delay = 0
                if self._stop.wait(max(0.0, delay)):
                    break

        t = threading.Thread(target=loop, name=f"{self.id}-{name}", daemon=True)
        self._timers.append(t)
        t.start()

    def guarded(self, fn: Callable, *args: Any, what: str = "", lock: bool = True) -> Exception | None:
        """Call fn(*args), under the agent lock unless ``lock`` is False. An exception is
        counted (``handler_errors``), kept as ``last_error``, logged rate-limited and returned:
        an agent never dies of a bad message, a bad block or a bug in one step."""
        what = what or getattr(fn, "__name__", "handler")
        try:
            if lock:
                with self.lock:
                    fn(*args)
            else:
                fn(*args)
            return None
        except Exception as e:  # an agent never dies of a bad message
            self.handler_errors += 1
            self.last_error = f"{what}: {type(e).__name__}: {e}"
            self.rlog.warning(f"{what}:{type(e).__name__}",
                              f"{what} failed: {type(e).__name__}: {e}\n{traceback.format_exc(limit=3)}")
            return e

    def _guarded_urgent(self, fn: Callable, *args: Any) -> None:
        with self._urgent_count_lock:
            self._urgent += 1
            self._no_urgent.clear()
        try:
            self.guarded(fn, *args)
        finally:
            with self._urgent_count_lock:
                self._urgent -= 1
                if self._urgent == 0:
                    self._no_urgent.set()

    def yield_to_urgent(self, timeout: float = 0.05) -> None:
        """Background work: wait (at most ``timeout``) until no urgent callback wants the lock."""
        self._no_urgent.wait(timeout)

    def note_decode_error(self, key: str, err: str) -> None:
        self.decode_errors[key] += 1
        self.last_error = f"{key}: {err}"
        self.rlog.warning(f"decode:{key}", f"dropped a bad payload on {key}: {err}")

    # -- status -------------------------------------------------------------
    def status(self) -> dict[str, Any]:
        base = {
            "kind": self.kind,
            "id": self.id,
            "version": __version__,
            "host": socket.gethostname(),
            "pid": os.getpid(),
            "uptime_s": round(time.monotonic() - self.started, 3),
            "state": self.state,
            "messages_in": dict(self.messages_in),
            "messages_out": dict(self.messages_out),
            "decode_errors": sum(self.decode_errors.values()),
            "decode_errors_by_key": dict(self.decode_errors),
            "dropped": self.drops.total(),
            "dropped_by_key": self.drops.by_key(),
            "handler_errors": self.handler_errors,
            "last_error": self.last_error,
        }
        try:
            with self.lock:
                base.update(self.status_extra())
        except Exception as e:
            base["status_error"] = f"{type(e).__name__}: {e}"
        return base

    def _on_status(self, q: zenoh.Query) -> None:
        try:
            q.reply(self.keys.status(self.kind, self.id), json.dumps(self.status(), default=str),
                    encoding=zenoh.Encoding.APPLICATION_JSON)
        except Exception as e:
            self.rlog.warning("status", f"status reply failed: {e}")
