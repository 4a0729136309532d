"""`sleevelink bench recorder`: recorder throughput against the mcap package's bare writer.

A separate publisher process sends 200-byte protocol messages (congestion
control BLOCK, so it goes as fast as the recorder keeps up) for 10 s to a
`sleevelink record` process. Afterwards the recording is read back:
``recorder_msgs_per_s`` is messages written over the span of their receive
times, ``lost`` is published minus written. In the same run the ``mcap``
package's Writer is fed the same messages in memory (``bare_writer_msgs_per_s``).
"""

from __future__ import annotations

import argparse
import io
import json
import os
import signal
import struct
import subprocess
import sys
import tempfile
import time

import msgpack

from protocol.keys import Keys
from runtime.json_file import json_out, write_json
from runtime.session import free_port, loopback
from runtime.stats import cpu_seconds

BENCH_STREAM = ("recorder", "feedback")  # under Keys.bench: outside every agent's streams
_PLACEHOLDER = 1 << 40  # packs as a fixed 8-byte uint64 that can be patched in place


def template(size: int) -> tuple[bytearray, int, int]:
    """A valid Feedback message of exactly `size` bytes and the offsets of its seq and t_ns values."""
    def pack(text: str) -> bytes:
        return msgpack.packb({"type": "feedback", "v": 1, "seq": _PLACEHOLDER, "t_ns": _PLACEHOLDER,
                              "cue": "text", "intensity": 0.0, "duration_s": 0.0, "text": text})
    base = len(pack(""))
    data = pack("x" * max(0, size - base - (1 if size - base > 31 else 0)))
    seq_at = data.index(b"\xa3seq\xcf") + 5
    t_at = data.index(b"\xa4t_ns\xcf") + 6
    return bytearray(data), seq_at, t_at


def publish(endpoint: str, namespace: str, seconds: float, size: int) -> dict:
    """Publisher side (runs in its own process): put as fast as congestion control allows."""
    import zenoh

    from runtime.session import ZenohSettings
    session = ZenohSettings(connect=[endpoint]).validate().open()
    pub = session.declare_publisher(Keys(namespace).bench(*BENCH_STREAM),
                                    congestion_control=zenoh.CongestionControl.BLOCK, express=False)
    deadline = time.monotonic() + 10.0
    while not pub.matching_status.matching and time.monotonic() < deadline:
        time.sleep(0.05)
    buf, seq_at, t_at = template(size)
    pack_into, put, now = struct.pack_into, pub.put, time.time_ns
    n = 0
    t0 = time.monotonic()
    end = t0 + seconds
    while True:
        for _ in range(1000):
            n += 1
            pack_into(">Q", buf, seq_at, n)
            pack_into(">Q", buf, t_at, now())
            put(bytes(buf))
        if time.monotonic() >= end:
            break
    elapsed = time.monotonic() - t0
    time.sleep(0.5)
    session.close()
    return {"published": n, "publish_s": elapsed, "bytes": len(buf)}


def bare_writer_rate(n: int, size: int) -> tuple[float, float]:
    """The mcap package's Writer, chunked and zstd as the recorder, fed n messages in memory."""
    from mcap.writer import CompressionType, Writer
    buf, seq_at, t_at = template(size)
    msgs = []
    for i in range(min(n, 50_000)):
        struct.pack_into(">Q", buf, seq_at, i + 1)
        struct.pack_into(">Q", buf, t_at, time.time_ns())
        msgs.append(bytes(buf))
    w = Writer(io.BytesIO(), compression=CompressionType.ZSTD)
    w.start()
    cid = w.register_channel(Keys().bench(*BENCH_STREAM), "msgpack", 0)
    t0, c0 = time.perf_counter(), time.process_time()
    for i in range(n):
        m = msgs[i % len(msgs)]
        t = time.time_ns()
        w.add_message(cid, t, m, t, i + 1)
    w.finish()
    return n / (time.perf_counter() - t0), n / (time.process_time() - c0)


def written(path: str, key: str) -> tuple[int, float]:
    from mcap.reader import make_reader
    n, first, last = 0, None, None
    with open(path, "rb") as f:
        for _s, ch, m in make_reader(f).iter_messages(log_time_order=False):
            if ch.topic == key:
                n += 1
                first = m.log_time if first is None else min(first, m.log_time)
                last = m.log_time if last is None else max(last, m.log_time)
    return n, ((last - first) / 1e9 if n > 1 else 0.0)


def main_recorder(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="sleevelink bench recorder", description=__doc__.splitlines()[0])
    p.add_argument("--json", type=json_out, metavar="OUT", help="write the figures as JSON here")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--size", type=int, default=200, help="payload bytes")
    args = p.parse_args(argv)
    ns = "benchrec"
    port = free_port()
    ep = loopback(port)
    with tempfile.TemporaryDirectory(prefix="sleevelink-bench-") as out:
        rec = subprocess.Popen([sys.executable, "-m", "fleet.record_cli", "--id", "bench",
                                "--namespace", ns, "--listen", ep, "--out", out, "--status-timeout", "0.2"],
                               stderr=subprocess.PIPE, text=True)
        try:
            cpu0 = cpu_seconds(rec.pid)
            pub = subprocess.run([sys.executable, "-m", "fleet.bench", "publish", ep, ns,
                                  str(args.seconds), str(args.size)],
                                 capture_output=True, text=True, timeout=args.seconds + 60)
            if pub.returncode != 0:
                print(f"sleevelink bench recorder: publisher failed: {pub.stderr.strip()[-500:]}", file=sys.stderr)
                return 1
            sent = json.loads(pub.stdout.strip().splitlines()[-1])
            time.sleep(1.5)  # let the recorder drain and close its last chunk
            rec_cpu = cpu_seconds(rec.pid) - cpu0
        finally:
            rec.send_signal(signal.SIGTERM)
            _, err = rec.communicate(timeout=60)
        files = sorted(os.path.join(out, f) for f in os.listdir(out) if f.endswith(".mcap"))
        if rec.returncode != 0 or not files:
            print(f"sleevelink bench recorder: recorder failed: {err.strip()[-500:]}", file=sys.stderr)
            return 1
        n, span = 0, 0.0
        for path in files:
            k, s = written(path, Keys(ns).bench(*BENCH_STREAM))
            n, span = n + k, span + s
    bare, bare_cpu = bare_writer_rate(max(n, 100_000), args.size)
    rate = n / span if span else 0.0
    res = {
        "recorder_msgs_per_s": round(rate),
        "lost": sent["published"] - n,
        "published": sent["published"],
        "written": n,
        "publisher_msgs_per_s": round(sent["published"] / sent["publish_s"]),
        "bare_writer_msgs_per_s": round(bare),
        "recorder_vs_bare": round(rate / bare, 3) if bare else None,
        # per CPU second: what each could do if it had a core to itself (the machine is shared)
        "recorder_msgs_per_cpu_s": round(n / rec_cpu) if rec_cpu > 0 else None,
        "bare_writer_msgs_per_cpu_s": round(bare_cpu),
        "payload_bytes": sent["bytes"],
        "seconds": args.seconds,
    }
    print(json.dumps(res, indent=2))
    if args.json:
        write_json(args.json, res)
    return 0


if __name__ == "__main__" and len(sys.argv) > 1 and sys.argv[1] == "publish":
    print(json.dumps(publish(sys.argv[2], sys.argv[3], float(sys.argv[4]), int(sys.argv[5]))))
