"""A chunked, zstd-compressed MCAP writer built for the recorder's hot path.

The ``mcap`` package's Writer spends about 5 us per message (a record object,
struct packs into a BytesIO, per-message statistics). The recorder appends
each message to a bytearray with one ``struct.pack`` instead (ChunkBuilder,
the receive thread) and hands finished chunks to McapFile (the writer thread),
which compresses, writes the chunk and its message indexes in one write and
keeps the summary. Everything else (header, channels, metadata, attachments,
indexes, statistics, footer) is serialised with the ``mcap`` package's own
record classes, so the file layout follows the spec record for record.

Crash safety: a chunk reaches the file whole (chunk + message indexes in one
write, then fsync), so after ``kill -9`` the file is readable up to its last
finished chunk. On ENOSPC the file is cut back to the end of the last whole
chunk, so what was written stays readable.
"""

from __future__ import annotations

import os
import struct
import sys
import zlib
from array import array
from collections import defaultdict
from dataclasses import dataclass, field

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Statistics,
    SummaryOffset,
)

from protocol import __version__

MAGIC = b"\x89MCAP0\r\n"
LIBRARY = f"sleevelink-recorder/{__version__}"
_MSG = struct.Struct("<BQHIQQ")  # opcode, record length, channel id, sequence, log time, publish time
_MSG_FIXED = 2 + 4 + 8 + 8
_SEQ_MASK = 0xFFFFFFFF  # MCAP sequence is uint32
_LITTLE = sys.byteorder == "little"


@dataclass
class ChunkData:
    """One finished chunk's uncompressed records and per-channel (log_time, offset) pairs."""

    records: bytes
    index: dict[int, list[int]]  # channel id -> [log_ns, offset, log_ns, offset, ...]
    n: int
    channels: list[Channel] = field(default_factory=list)


class ChunkBuilder:
    """Appends messages to the chunk in progress. Used from one thread only."""

    def __init__(self) -> None:
        self._reset()

    def _reset(self) -> None:
        self.buf = bytearray()
        self.index: dict[int, list[int]] = {}
        self.channels: list[Channel] = []
        self.n = 0
        self.first_ns = 0

    def add_channel(self, channel: Channel) -> None:
        rb = RecordBuilder()
        channel.write(rb)
        self.buf += rb.end()
        self.channels.append(channel)

    def add(self, cid: int, seq: int, log_ns: int, pub_ns: int, data: bytes) -> None:
        buf = self.buf
        idx = self.index.get(cid)
        if idx is None:
            idx = self.index[cid] = []
        idx.append(log_ns)
        idx.append(len(buf))
        buf += _MSG.pack(Opcode.MESSAGE, _MSG_FIXED + len(data), cid, seq & _SEQ_MASK, log_ns, pub_ns)
        buf += data
        if not self.n:
            self.first_ns = log_ns
        self.n += 1

    @property
    def size(self) -> int:
        return len(self.buf)

    def take(self) -> ChunkData:
        out = ChunkData(bytes(self.buf), self.index, self.n, self.channels)
        self._reset()
        return out


def _record(write) -> bytes:
    rb = RecordBuilder()
    write(rb)
    return rb.end()


def _u64s(values: list[int]) -> bytes:
    a = array("Q", values)
    if not _LITTLE:
        a.byteswap()
    return a.tobytes()


class McapFile:
    """One MCAP file being written. Used from one thread only (the writer thread)."""

    def __init__(self, path: str, zstd_level: int = 3, fsync: bool = True):
        self.path = path
        self.fsync = fsync
        self._zstd = zstandard.ZstdCompressor(level=zstd_level)
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self.pos = 0
        self.good = 0  # end of the last record that reached the file whole
        self.channels: dict[int, Channel] = {}
        self.counts: dict[int, int] = defaultdict(int)
        self.chunk_indexes: list[ChunkIndex] = []
        self.metadata_indexes: list[MetadataIndex] = []
        self.attachment_indexes: list[AttachmentIndex] = []
        self.messages = 0
        self.start_ns = 0
        self.end_ns = 0
        self.finished = False
        self._write(MAGIC + _record(Header("", LIBRARY).write))

    # -- raw output ---------------------------------------------------------
    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        try:
            while view:
                n = os.write(self._fd, view)
                view = view[n:]
                self.pos += n
        except OSError:
            self.cut_back()
            raise
        self.good = self.pos

    def cut_back(self) -> None:
        """Drop a record that reached the file only in part (e.g. the disk filled)."""
        try:
            os.ftruncate(self._fd, self.good)
            os.lseek(self._fd, self.good, os.SEEK_SET)
            self.pos = self.good
        except OSError:
            pass

    def _sync(self) -> None:
        if self.fsync:
            os.fsync(self._fd)

    # -- records --------------------------------------------------------------
    def write_chunk(self, chunk: ChunkData) -> None:
        raw = chunk.records
        compressed = self._zstd.compress(raw)
        times = [t for idx in chunk.index.values() for t in idx[0::2]]
        t0, t1 = (min(times), max(times)) if times else (0, 0)
        head = struct.pack("<BQQQQI", Opcode.CHUNK, 8 + 8 + 8 + 4 + 4 + 4 + 8 + len(compressed),
                           t0, t1, len(raw), zlib.crc32(raw))
        body = head + struct.pack("<I", 4) + b"zstd" + struct.pack("<Q", len(compressed)) + compressed
        chunk_start = self.pos
        parts = [body]
        offsets = {}
        at = chunk_start + len(body)
        for cid, idx in chunk.index.items():
            n = len(idx) * 8
            rec = struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 2 + 4 + n, cid, n) + _u64s(idx)
            offsets[cid] = at
            at += len(rec)
            parts.append(rec)
        self._write(b"".join(parts))
        self._sync()
        for ch in chunk.channels:
            self.channels[ch.id] = ch
        for cid, idx in chunk.index.items():
            self.counts[cid] += len(idx) // 2
        self.start_ns = t0 if not self.messages else min(self.start_ns, t0)
        self.end_ns = max(self.end_ns, t1)
        self.messages += chunk.n
        self.chunk_indexes.append(ChunkIndex(
            message_start_time=t0, message_end_time=t1, chunk_start_offset=chunk_start,
            chunk_length=len(body), message_index_offsets=offsets,
            message_index_length=at - chunk_start - len(body), compression="zstd",
            compressed_size=len(compressed), uncompressed_size=len(raw)))

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        offset = self.pos
        rec = _record(Metadata(name=name, metadata=data).write)
        self._write(rec)
        self.metadata_indexes.append(MetadataIndex(offset=offset, length=len(rec), name=name))

    def add_attachment(self, name: str, media_type: str, data: bytes, log_ns: int) -> None:
        offset = self.pos
        rec = _record(Attachment(create_time=log_ns, log_time=log_ns, name=name,
                                 media_type=media_type, data=data).write)
        self._write(rec)
        self._sync()
        self.attachment_indexes.append(AttachmentIndex(
            offset=offset, length=len(rec), log_time=log_ns, create_time=log_ns,
            data_size=len(data), name=name, media_type=media_type))

    def finish(self) -> None:
        """Data end, summary (channels, statistics, indexes), summary offsets, footer."""
        if self.finished:
            return
        self._write(_record(DataEnd(0).write))
        summary_start = self.pos
        groups: list[tuple[int, bytes]] = [
            (Opcode.CHANNEL, b"".join(_record(c.write) for c in self.channels.values())),
            (Opcode.STATISTICS, _record(self._statistics().write)),
            (Opcode.CHUNK_INDEX, b"".join(_record(i.write) for i in self.chunk_indexes)),
            (Opcode.ATTACHMENT_INDEX, b"".join(_record(i.write) for i in self.attachment_indexes)),
            (Opcode.METADATA_INDEX, b"".join(_record(i.write) for i in self.metadata_indexes)),
        ]
        summary = bytearray()
        offsets = []
        for opcode, data in groups:
            if data:
                offsets.append(SummaryOffset(opcode, summary_start + len(summary), len(data)))
                summary += data
        offset_start = summary_start + len(summary)
        summary += b"".join(_record(o.write) for o in offsets)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start),
                         zlib.crc32(summary))
        self._write(bytes(summary) + _record(Footer(summary_start, offset_start, crc).write) + MAGIC)
        self._sync()
        self.finished = True

    def _statistics(self) -> Statistics:
        return Statistics(
            attachment_count=len(self.attachment_indexes), channel_count=len(self.channels),
            channel_message_counts=dict(self.counts), chunk_count=len(self.chunk_indexes),
            message_count=self.messages, message_end_time=self.end_ns,
            message_start_time=self.start_ns, metadata_count=len(self.metadata_indexes),
            schema_count=0)

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1
