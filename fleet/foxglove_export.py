"""`sleevelink record export FILE.mcap --format foxglove -o OUT.mcap`: a recording Foxglove can read.

Every channel of OUT is json-encoded with a jsonschema schema (fleet/foxglove.py
says what goes where: each recorded key as itself, plus Foxglove's
FrameTransform, PoseInFrame, SceneUpdate and Log channels). Log times are the
recording's; publish times the messages' own ``t_ns``. The recording's
metadata and attachments are copied across.
"""

from __future__ import annotations

import argparse
import json
import sys

from mcap.writer import CompressionType, Writer

from protocol import __version__
from protocol.keys import Keys

from .foxglove import Converter
from .mcap_read import Recording, RecordingError


class FoxgloveWriter:
    """json channels with jsonschema schemas, registered on first use."""

    def __init__(self, f):
        self.w = Writer(f, compression=CompressionType.ZSTD)
        self.w.start(profile="", library=f"sleevelink-export/{__version__}")
        self.schemas: dict[str, int] = {}
        self.channels: dict[tuple[str, str], int] = {}
        self.written = 0

    def channel(self, topic: str, schema_name: str, schema: dict) -> int:
        cid = self.channels.get((topic, schema_name))
        if cid is None:
            sid = self.schemas.get(schema_name)
            if sid is None:
                sid = self.schemas[schema_name] = self.w.register_schema(
                    schema_name, "jsonschema", json.dumps(schema).encode())
            cid = self.channels[(topic, schema_name)] = self.w.register_channel(topic, "json", sid)
        return cid

    def write(self, topic: str, schema_name: str, schema: dict, msg: dict, log_ns: int, pub_ns: int) -> None:
        cid = self.channel(topic, schema_name, schema)
        self.w.add_message(cid, log_time=log_ns, publish_time=pub_ns, sequence=self.written & 0xFFFFFFFF,
                           data=json.dumps(msg, separators=(",", ":")).encode())
        self.written += 1

    def finish(self) -> None:
        self.w.finish()


def export_foxglove(src: str, out: str) -> tuple[int, int, int]:
    """(messages in, messages out, channels out)."""
    n_in = 0
    with Recording(src) as rec, open(out, "wb") as f:
        meta = rec.metadata()
        conv = Converter(Keys(meta.get("recorder", {}).get("namespace", Keys().namespace)))
        fw = FoxgloveWriter(f)
        for name, data in meta.items():
            fw.w.add_metadata(name, data)
        for a in rec.attachments():
            fw.w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        for ch, m in rec.messages():
            n_in += 1
            for topic, schema_name, schema, msg in conv.convert(ch.topic, m.data, m.log_time):
                pub = msg.get("t_ns") if isinstance(msg.get("t_ns"), int) else m.publish_time
                fw.write(topic, schema_name, schema, msg, m.log_time, pub or m.log_time)
        fw.finish()
    return n_in, fw.written, len(fw.channels)


FORMATS = {"foxglove": export_foxglove}


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="sleevelink record export", description=__doc__.splitlines()[0])
    p.add_argument("file", help="a finished .mcap recording")
    p.add_argument("--format", choices=tuple(FORMATS), default="foxglove")
    p.add_argument("-o", "--out", required=True, metavar="OUT.mcap")
    args = p.parse_args(argv)
    try:
        n_in, n_out, n_ch = FORMATS[args.format](args.file, args.out)
    except RecordingError as e:
        print(f"sleevelink record export: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"sleevelink record export: {args.out}: {e.strerror}", file=sys.stderr)
        return 2
    print(f"{args.out}: {n_in} messages in, {n_out} out on {n_ch} json channels ({args.format})")
    return 0
