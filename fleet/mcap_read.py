"""Opening recordings for replay, viz and repair, with errors that name the problem.

A file that is missing, not MCAP, or truncated (no footer, e.g. the recorder
was killed) raises :class:`RecordingError` with one line that says which and
what to do, never a traceback.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterable, Iterator
from typing import IO

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader
from mcap.summary import Summary

from .mcap_out import MAGIC


class RecordingError(RuntimeError):
    """A recording that cannot be used as it is; the message names the file."""


def check_file(path: str, need_footer: bool = True) -> None:
    if not os.path.isfile(path):
        raise RecordingError(f"{path}: no such file")
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        head = f.read(len(MAGIC))
        f.seek(max(0, size - len(MAGIC)))
        tail = f.read(len(MAGIC))
    if head != MAGIC:
        raise RecordingError(f"{path}: not an MCAP file (it does not start with the MCAP magic bytes)")
    if need_footer and (size < 2 * len(MAGIC) + 9 or tail != MAGIC):
        raise RecordingError(
            f"{path}: truncated MCAP file (no footer; was the recorder killed?) - "
            f"`sleevelink record repair {path} -o OUT` recovers every finished chunk")


class Recording:
    """A finished recording: summary, channels, messages in log-time order."""

    def __init__(self, path: str):
        check_file(path)
        self.path = path
        self._f: IO[bytes] = open(path, "rb")
        try:
            self.reader = make_reader(self._f)
            summary = self.reader.get_summary()
        except (McapError, ValueError, EOFError, OSError, struct.error) as e:
            self._f.close()
            raise RecordingError(f"{path}: unreadable MCAP summary ({e})") from None
        if summary is None:
            self._f.close()
            raise RecordingError(f"{path}: MCAP file without a summary; repair it with `sleevelink record repair`")
        self.summary: Summary = summary

    @property
    def channels(self) -> dict[int, Channel]:
        return self.summary.channels

    @property
    def message_count(self) -> int:
        st = self.summary.statistics
        return st.message_count if st else 0

    def topics(self, patterns: Iterable[str] | None) -> list[str]:
        import zenoh  # key-expression matching only

        from .keyexprs import key_expr
        all_topics = sorted({c.topic for c in self.channels.values()})
        if not patterns:
            return all_topics
        exprs = [key_expr(p) for p in patterns]
        return [t for t in all_topics if any(e.intersects(zenoh.KeyExpr(t)) for e in exprs)]

    def messages(self, topics: list[str] | None = None) -> Iterator[tuple[Channel, Message]]:
        try:
            for _schema, channel, message in self.reader.iter_messages(topics=topics, log_time_order=True):
                yield channel, message
        except (McapError, ValueError, EOFError, struct.error) as e:
            raise RecordingError(f"{self.path}: damaged chunk ({e})") from None

    def metadata(self) -> dict[str, dict[str, str]]:
        return {m.name: dict(m.metadata) for m in self.reader.iter_metadata()}

    def attachments(self):
        return list(self.reader.iter_attachments())

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> Recording:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Salvage:
    """Every whole record of a possibly truncated file, streamed; ``stopped`` says why reading ended."""

    def __init__(self, path: str):
        check_file(path, need_footer=False)
        self.path = path
        self.stopped = ""

    def __iter__(self) -> Iterator:
        with open(self.path, "rb") as f:
            try:
                yield from StreamReader(f, validate_crcs=True).records
            except (McapError, ValueError, EOFError, OSError, MemoryError, struct.error) as e:
                # cut short: a truncated chunk raises before yielding any of its messages
                cut = isinstance(e, (struct.error, EOFError)) or type(e).__name__ == "EndOfFile"
                self.stopped = "the file ends inside a record" if cut else f"{type(e).__name__}: {e}"
