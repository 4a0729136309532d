"""The recorder: Zenoh samples in, chunked MCAP files out.

Two threads. The receive thread (``on_sample``, ``tick``) stamps the receive
time, reads seq and t_ns from the envelope and appends the payload bytes as
received to the chunk in progress; the chunk closes after ``chunk_s`` seconds
of data or ``chunk_bytes`` bytes. The writer thread compresses and writes
finished chunks, metadata and attachments in order. A bounded queue between
them means a slow disk slows the receive thread, which lets the Zenoh FIFO
fill, which blocks the publishers (congestion control BLOCK): back-pressure
instead of loss.

One MCAP channel per key, message encoding ``msgpack`` (the MCAP registry's
well-known name) with schema id 0: msgpack is self-describing and the message
type travels in the channel metadata (``type``), taken from the first sample's
Zenoh encoding (``application/msgpack;<type>``) or else from the key. Keys ending in
``/calibration`` carry a JSON calibration report: it is recorded as a message
on a ``json`` channel and also kept as an attachment.
"""

from __future__ import annotations

import errno
import json
import logging
import os
import queue
import threading
import time
from collections import defaultdict
from dataclasses import dataclass
from typing import Any

from mcap.records import Channel

from protocol.encoding import type_of
from protocol.keys import CALIBRATION, Keys, parse_key
from runtime.drops import DropCounter

from .envelope import seq_and_time
from .mcap_out import ChunkBuilder, McapFile


@dataclass
class RecorderConfig:
    out_dir: str
    rec_id: str = "recorder"
    namespace: str = "sleevelink"
    chunk_s: float = 1.0
    chunk_bytes: int = 1 << 20
    rotate_bytes: int | None = None
    rotate_s: float | None = None
    fsync: bool = True
    queue_chunks: int = 64


class Recorder:
    def __init__(self, cfg: RecorderConfig, log: logging.Logger | None = None):
        self.cfg = cfg
        self.keys = Keys(cfg.namespace)
        self.log = log or logging.getLogger("sleevelink.recorder")
        self.builder = ChunkBuilder()
        self.channels: dict[str, Channel] = {}   # key -> channel, stable over rotation
        self.cids: dict[str, int] = {}           # keys already declared in the current file
        self._in_file: set[str] = set()          # channels declared in the current file
        self._lock = threading.Lock()            # flushed_by_key: written by the writer, read by status
        self.received = 0
        self.undecoded = 0                       # publish time fell back to receive time
        self.gaps = DropCounter(self.keys)       # samples a drop stream lost before they got here
        self.not_recorded = 0                    # arrived after recording stopped
        self.flushed = 0                         # messages in finished chunks on disk
        self.flushed_by_key: dict[str, int] = defaultdict(int)
        self.attachments = 0
        self.calibrations: set[tuple[str, str]] = set()  # (sleeve, model id) whose report is attached
        self.missed: dict[str, int] = defaultdict(int)  # publisher -> samples lost before they came
        self.files: list[str] = []
        self.file: McapFile | None = None
        self.file_started = 0.0
        self.error = ""
        self.stopped = threading.Event()         # recording stopped (finished or failed)
        self._metadata: list[tuple[str, dict[str, str]]] = []
        self._ops: queue.Queue = queue.Queue(maxsize=cfg.queue_chunks)
        self._writer = threading.Thread(target=self._write_loop, name="recorder-writer", daemon=True)
        self._seq_file = 0

    # -- life cycle (receive thread) ----------------------------------------
    def start(self, metadata: list[tuple[str, dict[str, str]]]) -> None:
        os.makedirs(self.cfg.out_dir, exist_ok=True)
        self._metadata = metadata
        self._writer.start()
        self._open_next()

    def _open_next(self) -> None:
        self._seq_file += 1
        stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime())
        path = os.path.join(self.cfg.out_dir, f"{self.cfg.rec_id}-{stamp}-{self._seq_file:03d}.mcap")
        self.cids = {}
        self._in_file = set()
        self.file_started = time.monotonic()
        self._ops.put(("open", path))
        for name, data in self._metadata:
            self._ops.put(("metadata", name, data))

    def finish(self) -> None:
        """Close the chunk in progress, finish the file (summary, footer) and stop the writer."""
        if not self._writer.is_alive():
            return
        self._close_chunk()
        self._ops.put(("finish",))
        self._ops.put(("stop",))
        self._writer.join()

    # -- hot path (receive thread) ------------------------------------------
    def on_sample(self, key: str, data: bytes, recv_ns: int, encoding: object = None) -> None:
        """One sample as received; ``encoding`` (the sample's Zenoh encoding) is read only for
        the first sample on a key: it names the message type the channel carries."""
        if self.stopped.is_set():
            self.not_recorded += 1
            return
        cid = self.cids.get(key)
        if cid is None:
            cid = self._declare(key, data, recv_ns, encoding)
            if cid is None:
                return
        st = seq_and_time(data)
        if st is None:
            self.undecoded += 1
            self.builder.add(cid, 0, recv_ns, recv_ns, data)
        else:
            self.builder.add(cid, st[0], recv_ns, st[1], data)
            self.gaps.note(key, st[0])
        self.received += 1
        if self.builder.size >= self.cfg.chunk_bytes:
            self._close_chunk()

    def on_miss(self, publisher: str, n: int) -> None:
        """Zenoh's sample-miss detection saw ``n`` samples of one publisher lost on the way
        (its sequence numbers jumped): called on Zenoh's thread."""
        with self._lock:
            self.missed[publisher] += n

    def tick(self, now_ns: int) -> None:
        """Close a chunk that holds chunk_s of data; rotate the file when it is due."""
        b = self.builder
        if b.n and now_ns - b.first_ns >= self.cfg.chunk_s * 1e9:
            self._close_chunk()
        if self._rotation_due():
            self._close_chunk()
            self._ops.put(("finish",))
            self._open_next()

    def _rotation_due(self) -> bool:
        c, f = self.cfg, self.file
        if f is None or self.stopped.is_set() or not f.messages:
            return False
        if c.rotate_bytes and f.pos >= c.rotate_bytes:
            return True
        return bool(c.rotate_s and time.monotonic() - self.file_started >= c.rotate_s)

    def _close_chunk(self) -> None:
        if self.builder.n:
            self._ops.put(("chunk", self.builder.take()))

    def _declare(self, key: str, data: bytes, recv_ns: int, encoding: object = None) -> int | None:
        """First message on a key in this file: declare its channel (and keep calibrations)."""
        ch = self.channels.get(key)
        parts = parse_key(key)
        calibration = parts is not None and parts.stream == CALIBRATION
        if ch is None:
            mtype = type_of(encoding) or self.keys.stream_of(key) or ""  # the sample's word first
            ch = Channel(id=len(self.channels) + 1, topic=key, message_encoding="json" if calibration else "msgpack",
                         schema_id=0, metadata={"type": mtype})
            self.channels[key] = ch
        if key not in self._in_file:
            self.builder.add_channel(ch)
            self._in_file.add(key)
        if calibration:
            self._attach_calibration(key, parts.id, data, recv_ns)
            self.builder.add(ch.id, 0, recv_ns, recv_ns, data)
            self.received += 1
            return None  # never cached: every calibration report becomes an attachment
        self.cids[key] = ch.id
        return ch.id

    def attach(self, name: str, media_type: str, data: bytes, log_ns: int) -> None:
        """An attachment between the messages received before it and those after (receive thread)."""
        if self.stopped.is_set():
            return
        self._close_chunk()
        self._ops.put(("attachment", name, media_type, bytes(data), log_ns))
        self.attachments += 1

    def _attach_calibration(self, key: str, sid: str, data: bytes, recv_ns: int) -> None:
        if not self.attach_calibration(sid, data, recv_ns):
            self.log.warning("calibration report on %s is not JSON; recorded as a message only", key)

    def attach_calibration(self, sid: str, data: bytes, recv_ns: int) -> bool:
        """A sleeve's calibration report as ``calibration/<sleeve>/<model_id>.json``, once per model;
        False when it is not JSON."""
        try:
            report = json.loads(data)
        except (ValueError, UnicodeDecodeError):
            return False
        model = str(report.get("model_id", "")) if isinstance(report, dict) else ""
        if model and (sid, model) in self.calibrations:
            return True
        self.calibrations.add((sid, model))
        self.attach(f"calibration/{sid}/{model or recv_ns}.json", "application/json", data, recv_ns)
        return True

    # -- writer thread ------------------------------------------------------
    def _write_loop(self) -> None:
        while True:
            op = self._ops.get()
            if op[0] == "stop":
                return
            if self.stopped.is_set() and op[0] != "open":
                continue
            try:
                self._apply(op)
            except Exception as e:  # the writer must never die silently: the receive thread would block
                self._fail(e)

    def _apply(self, op: tuple) -> None:
        """One writer operation: ``(name, *args)`` -> the ``_op_<name>`` method (WRITER_OPS)."""
        WRITER_OPS[op[0]](self, *op[1:])

    def _op_open(self, path: str) -> None:
        if self.stopped.is_set():
            return
        self.file = McapFile(path, fsync=self.cfg.fsync)
        self.files.append(path)
        self.log.info("recording to %s", path)

    def _op_chunk(self, chunk) -> None:
        self.file.write_chunk(chunk)
        topics = {c.id: c.topic for c in self.file.channels.values()}
        with self._lock:
            self.flushed += chunk.n
            for cid, idx in chunk.index.items():
                self.flushed_by_key[topics[cid]] += len(idx) // 2

    def _op_metadata(self, name: str, data: dict[str, str]) -> None:
        self.file.add_metadata(name, data)

    def _op_attachment(self, name: str, media_type: str, data: bytes, log_ns: int) -> None:
        self.file.add_attachment(name, media_type, data, log_ns)

    def _op_finish(self) -> None:
        self.file.finish()
        self.file.close()
        self.log.info("finished %s: %d messages", self.file.path, self.file.messages)

    def _fail(self, e: Exception) -> None:
        """Stop recording, keep what is on disk, say why in status and log."""
        if isinstance(e, OSError):
            what = "disk full" if e.errno == errno.ENOSPC else f"write error ({e.strerror})"
        else:
            what = f"writer error ({type(e).__name__}: {e})"
        self.error = f"{what}: {self.file.path if self.file else self.cfg.out_dir}"
        self.stopped.set()
        kept = self.file.messages if self.file else 0
        if self.file is not None:
            try:
                self.file.finish()
            except Exception:  # e.g. no room for the summary: the file stays readable up to its last chunk
                self.file.cut_back()
            self.file.close()
        self.log.error("recording stopped, %s; kept %d messages in %s (%d in all)",
                       self.error, kept, self.file.path if self.file else "-", self.flushed)

    # -- status ---------------------------------------------------------------
    def _per_channel(self) -> dict[str, int]:
        with self._lock:
            return dict(self.flushed_by_key)

    def _missed(self) -> dict[str, int]:
        with self._lock:
            return dict(self.missed)

    def status(self) -> dict[str, Any]:
        f, missed = self.file, self._missed()
        return {
            "recording": not self.stopped.is_set(),
            "error": self.error,
            "file": f.path if f else "",
            "files": list(self.files),
            "bytes": f.pos if f else 0,
            "received": self.received,
            "flushed": self.flushed,
            "pending": self.received - self.flushed,
            "messages_per_channel": self._per_channel(),
            "channels": len(self.channels),
            "attachments": self.attachments,
            "publish_time_fallbacks": self.undecoded,
            "drops": self.not_recorded,
            # protocol/qos.py: what the recording lacks of the streams that may drop under load
            "dropped": self.gaps.total(),
            "dropped_by_key": self.gaps.by_key(),
            # the same loss seen by Zenoh (zenoh.ext sample-miss detection), per publisher, on every stream
            "samples_missed": sum(missed.values()),
            "samples_missed_by_publisher": missed,
        }


# What the receive thread queues for the writer thread ("stop" ends the writer loop).
WRITER_OPS = {
    "open": Recorder._op_open,
    "chunk": Recorder._op_chunk,
    "metadata": Recorder._op_metadata,
    "attachment": Recorder._op_attachment,
    "finish": Recorder._op_finish,
}
