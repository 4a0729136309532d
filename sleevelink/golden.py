"""Re-record the golden recording: `python -m sleevelink.golden [--out tests/data]`.

A scripted run of the real agents as separate processes over Zenoh on
loopback: the recorder (this project's own), an interpreter, then a simulated
sleeve playing a short operator script. The sleeve stores the model it
calibrates under OUT/golden_model/ so that tests can load the same model
offline. Re-run this when the protocol or a core's intended behaviour changes.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from protocol.keys import Keys
from runtime.session import ZenohSettings, free_port, loopback

NAMESPACE = "golden"
SLEEVE, INTERPRETER = "s1", "i1"
SCRIPT = {
    "vocabulary": "biosleeve16",
    "calibration": {"seconds_per_gesture": 2, "gestures": ["rest", "fist", "open_hand"], "force": [0.3, 1.0]},
    "timeline": [
        {"gesture": "rest", "duration_s": 0.6, "force": 0.5, "forearm": [0, -20, 0], "upper_arm": [0, 0, 0]},
        {"gesture": "fist", "duration_s": 1.2, "force": [0.3, 0.9], "note": "rover1 forward, speed by force"},
        {"gesture": "open_hand", "duration_s": 0.8, "force": 0.6, "forearm": [0, -10, 5]},
        {"gesture": "rest", "duration_s": 0.5, "force": 0.5},
    ],
}
KEYS = Keys(NAMESPACE)
RECORDED = [KEYS.all_of("sleeve"), KEYS.all_of("interpreter"), KEYS.all_robot_cmds()]


def _start(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "sleevelink.cli", *args], stderr=subprocess.PIPE, text=True)


def _status(session, keys: Keys, kind: str, aid: str) -> dict | None:
    for reply in session.get(keys.status(kind, aid), timeout=1.0):
        if reply.ok is not None:
            return json.loads(reply.ok.payload.to_string())
    return None


def _wait(what: str, pred, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return
        time.sleep(0.2)
    raise RuntimeError(f"golden run: timed out waiting for {what}")


def record(out: Path) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    ep, keys = loopback(free_port()), KEYS
    common = ["--namespace", NAMESPACE, "--connect", ep]
    with tempfile.TemporaryDirectory(prefix="sleevelink-golden-") as tmp:
        script = Path(tmp) / "script.yaml"
        script.write_text(yaml.safe_dump(SCRIPT, sort_keys=False))
        procs = [_start("record", "--id", "golden", "--namespace", NAMESPACE, "--listen", ep,
                        "--out", f"{tmp}/rec", *sum((["--keys", k] for k in RECORDED), []))]
        session = ZenohSettings(connect=[ep]).validate().open()
        try:
            _wait("the recorder", lambda: _status(session, keys, "recorder", "golden"), 20)
            procs.append(_start("interpreter", "--id", INTERPRETER, "--sleeve", SLEEVE, *common))
            _wait("the interpreter", lambda: _status(session, keys, "interpreter", INTERPRETER), 20)
            procs.append(_start("sleeve", "--id", SLEEVE, "--script", str(script), "--seed", "1",
                                "--model-dir", str(out / "golden_model"), *common))
            need = int(sum(seg["duration_s"] for seg in SCRIPT["timeline"]) * 1000)  # samples at 1 kHz

            def done() -> bool:  # the timeline has played once (the sim then starts it again)
                st = _status(session, keys, "sleeve", SLEEVE) or {}
                return st.get("samples", 0) >= need
            _wait("the sleeve script to finish", done, 120)
        finally:
            session.close()
            for p in reversed(procs):
                p.send_signal(signal.SIGTERM)
                time.sleep(0.5)
            errors = [p.communicate(timeout=30)[1] for p in procs]
        if procs[0].returncode != 0:
            raise RuntimeError(f"golden run: the recorder failed: {errors[0][-800:]}")
        [path] = sorted((Path(tmp) / "rec").glob("*.mcap"))
        dst = out / f"golden_{SLEEVE}.mcap"
        shutil.copyfile(path, dst)
    return dst


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sleevelink.golden", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("tests/data"))
    args = p.parse_args(argv)
    dst = record(args.out)
    print(f"{dst}: {os.path.getsize(dst) / 1024:.0f} KiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
