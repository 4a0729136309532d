"""`sleevelink bench codec`: encode and decode time per message type, beside plain msgpack.

The yardstick is msgpack's own packb/unpackb of the same wire map in the same run
(no checks at all), so the figures compare across machines as ratios.
``--against REV`` also times the codec of an earlier commit (its protocol/messages.py
and schema.py, taken from git into a scratch package) on the same messages.
"""

from __future__ import annotations

import argparse
import importlib
import subprocess
import sys
import tempfile
import timeit
from pathlib import Path
from types import ModuleType

import msgpack
import numpy as np

from protocol import messages
from runtime.json_file import json_out, write_json

ROOT = Path(__file__).resolve().parents[1]


def examples() -> dict[str, dict]:
    """Keyword arguments of one typical message of each type (an EMG block is 5 ms of 16 channels)."""
    rng = np.random.default_rng(0)
    return {
        "emg": {"seq": 3, "t_ns": 10**18, "fs": 1000.0, "samples": rng.normal(size=(5, 16)).astype(np.float32)},
        "imu": {"seq": 1, "t_ns": 10**18, "forearm": (10.0, -60.0, 170.0), "upper_arm": (0.0, 5.0, -3.0)},
        "gesture": {"seq": 9, "t_ns": 10**18, "class_name": "point", "class_index": 6, "confidence": 0.93,
                    "rho": 2.5, "rho_norm": 0.4, "pitch_bin": 2, "window_ms": 200.0, "model_id": "m-1"},
        "feedback": {"seq": 1, "t_ns": 10**18, "cue": "vibration", "intensity": 0.7, "duration_s": 0.5},
        "interpreter_state": {"seq": 1, "t_ns": 10**18, "sleeve": "s1", "command_set": "rover1",
                              "selected_robot": "rover1", "fsm_state": "Idle",
                              "last_command": {"ctype": "VJ", "name": "drive", "linear": 0.3}},
        "robot_cmd": {"seq": 5, "t_ns": 10**18, "ctype": "VJ", "name": "drive",
                      "args": {"linear": 0.4, "angular": -0.2}, "ttl_ms": 300, "source": "i1"},
        "robot_state": {"seq": 1, "t_ns": 10**18, "kind": "arm", "mode": "mm",
                        "pose": (0.1, 0.2, 0.3, 0.0, 0.0, 1.0), "joints": (0.1,) * 7, "last_cmd_seq": 5,
                        "extra": {"gripper": 0.5, "holding": "cube"}},
        "robot_event": {"seq": 1, "t_ns": 10**18, "event": "goal_reached", "detail": "within 0.2 m",
                        "data": {"error_m": 0.2}},
        "perception": {"seq": 1, "t_ns": 10**18, "objects": tuple(
            {"id": f"obj{i}", "cls": "box", "position": (0.5, 0.1 * i, 0.7), "size": (0.05, 0.05, 0.1)}
            for i in range(4))},
        "estop": {"seq": 1, "t_ns": 10**18, "engaged": True, "source": "cli", "reason": "test"},
    }


def _per_call_us(fn, number: int) -> float:
    return min(timeit.repeat(fn, number=number, repeat=5)) / number * 1e6


def time_codec(mod: ModuleType, number: int) -> dict[str, dict[str, float]]:
    out = {}
    for mtype, kw in examples().items():
        msg = mod.MESSAGE_TYPES[mtype](**kw)
        data = mod.encode(msg)
        out[mtype] = {"bytes": len(data), "encode_us": _per_call_us(lambda msg=msg: mod.encode(msg), number),
                      "decode_us": _per_call_us(lambda data=data: mod.decode(data), number)}
    return out


def time_msgpack(number: int) -> dict[str, dict[str, float]]:
    out = {}
    for mtype, kw in examples().items():
        data = messages.encode(messages.MESSAGE_TYPES[mtype](**kw))
        wire = msgpack.unpackb(data, raw=False)
        out[mtype] = {"encode_us": _per_call_us(lambda wire=wire: msgpack.packb(wire, use_bin_type=True), number),
                      "decode_us": _per_call_us(lambda data=data: msgpack.unpackb(data, raw=False), number)}
    return out


def codec_at(rev: str, scratch: Path) -> ModuleType:
    """protocol/messages.py and schema.py of commit ``rev`` as an importable package."""
    pkg = scratch / f"codec_{rev.replace('/', '_')}"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for name in ("messages.py", "schema.py"):
        text = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:protocol/{name}"],
                              check=True, capture_output=True, text=True).stdout
        (pkg / name).write_text(text)
    sys.path.insert(0, str(scratch))
    return importlib.import_module(f"{pkg.name}.messages")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="sleevelink bench codec", description=__doc__.splitlines()[0])
    p.add_argument("--against", metavar="REV", help="also time the codec of this git commit")
    p.add_argument("--number", type=int, default=2000, help="calls per timing (best of 5)")
    p.add_argument("--json", type=json_out, help="write the figures here")
    args = p.parse_args(argv)
    report: dict = {"yardstick": time_msgpack(args.number), "codec": time_codec(messages, args.number)}
    with tempfile.TemporaryDirectory() as scratch:
        if args.against:
            report["against"] = {"rev": args.against,
                                 "codec": time_codec(codec_at(args.against, Path(scratch)), args.number)}
    cols = ["type", "bytes", "enc us", "dec us", "msgpack enc", "msgpack dec"]
    if args.against:
        cols += [f"{args.against} enc", f"{args.against} dec", "dec speed-up"]
    print("  ".join(f"{c:>14}" for c in cols))
    for mtype, new in report["codec"].items():
        ys = report["yardstick"][mtype]
        row = [mtype, new["bytes"], new["encode_us"], new["decode_us"], ys["encode_us"], ys["decode_us"]]
        if args.against:
            old = report["against"]["codec"][mtype]
            row += [old["encode_us"], old["decode_us"], old["decode_us"] / new["decode_us"]]
        print("  ".join(f"{x:>14.2f}" if isinstance(x, float) else f"{x:>14}" for x in row))
    if args.json:
        write_json(args.json, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
