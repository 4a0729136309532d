"""`sleevelink record repair FILE -o OUT`: a complete, indexed copy of what survived.

Reads the damaged file record by record (the ``mcap`` package's stream reader),
keeps every whole chunk, and writes channels, messages, metadata and
attachments again with the ``mcap`` package's own Writer, so the copy has a
summary, chunk and message indexes and a footer.
"""

from __future__ import annotations

import argparse
import sys

from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from .mcap_read import RecordingError, Salvage


def repair(src: str, dst: str) -> dict:
    records = Salvage(src)
    counts = {"messages": 0, "channels": 0, "metadata": 0, "attachments": 0}
    with open(dst, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(library="sleevelink-repair")
        schemas: dict[int, int] = {0: 0}
        channels: dict[int, int] = {}
        for r in records:
            if isinstance(r, Schema) and r.id not in schemas:
                schemas[r.id] = w.register_schema(r.name, r.encoding, r.data)
            elif isinstance(r, Channel) and r.id not in channels:
                channels[r.id] = w.register_channel(r.topic, r.message_encoding,
                                                    schemas.get(r.schema_id, 0), dict(r.metadata))
                counts["channels"] += 1
            elif isinstance(r, Message) and r.channel_id in channels:
                w.add_message(channels[r.channel_id], r.log_time, r.data, r.publish_time, r.sequence)
                counts["messages"] += 1
            elif isinstance(r, Metadata):
                w.add_metadata(r.name, dict(r.metadata))
                counts["metadata"] += 1
            elif isinstance(r, Attachment):
                w.add_attachment(r.create_time, r.log_time, r.name, r.media_type, r.data)
                counts["attachments"] += 1
        w.finish()
    if not counts["channels"] and records.stopped:
        raise RecordingError(f"{src}: nothing to recover ({records.stopped})")
    counts["stopped"] = records.stopped
    return counts


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="sleevelink record repair",
                                description="write a complete, indexed copy of a damaged recording")
    p.add_argument("file", help="the damaged .mcap file")
    p.add_argument("-o", "--out", required=True, help="where to write the repaired copy")
    args = p.parse_args(argv)
    if args.out == args.file:
        print("sleevelink record repair: -o must name a new file, not the input", file=sys.stderr)
        return 2
    try:
        c = repair(args.file, args.out)
    except RecordingError as e:
        print(f"sleevelink record repair: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"sleevelink record repair: {args.out}: {e.strerror}", file=sys.stderr)
        return 2
    tail = f"; the rest was cut short ({c['stopped']})" if c["stopped"] else "; the file was complete"
    print(f"{args.out}: {c['messages']} messages on {c['channels']} channels, "
          f"{c['metadata']} metadata, {c['attachments']} attachments{tail}")
    return 0
