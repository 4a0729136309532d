"""`sleevelink calibrate --sleeve ID`: prompt the operator through each gesture, have the sleeve train, print the report.

Talks to a running sleeve agent over its calibration queryable
(Keys.sleeve_calibration): start, record each gesture for --seconds (default 6,
seed 000; --one-shot: one 2 s example, seed 003), then train. The report: the
cross-validated accuracy, the confusion matrix (also saved as a PNG), each
class's rho range and the training time.

The countdown before each gesture is recorded as rest too (not with --one-shot),
without the operator's reaction at its start and REST_LEAD_S before the prompt: the
rests between gestures, as the stream evaluation's calibration trains them
(docs/interpreter.md, "Intent safety"). A classifier that only saw a separate rest
recording calls a relaxing forearm a gesture.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from tqdm import tqdm

from protocol.keys import Keys
from runtime.json_file import json_out, write_json
from runtime.logs import setup_logging
from runtime.session import ZenohSettings, add_zenoh_args

from .calibration import report_text
from .figures import confusion_figure

REST_LEAD_S = 0.3  # the rest between gestures ends this long before the next prompt (people lead it)


class CalibrationError(RuntimeError):
    pass


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sleevelink calibrate", description=__doc__.splitlines()[0])
    p.add_argument("--sleeve", required=True, help="id of the running sleeve agent")
    p.add_argument("--seconds", type=float, default=6.0, help="seconds per gesture (seed 000: 6)")
    p.add_argument("--one-shot", action="store_true", help="one 2 s example per gesture (seed 003)")
    p.add_argument("--adapt", action="store_true",
                   help="a returning user: one recording a gesture, adapted with the sleeve's earlier calibrations")
    p.add_argument("--gestures", help="comma-separated gesture names (default: the sleeve's vocabulary)")
    p.add_argument("--countdown", type=int, default=3,
                   help="seconds counted down before each gesture, recorded as rest (0: none)")
    p.add_argument("--classifier", choices=("svm", "lda", "l1"),
                   help="default: the sleeve's default (svm; lda for --one-shot)")
    p.add_argument("--png", type=Path, default=Path("confusion.png"), help="where to save the confusion matrix")
    p.add_argument("--json", type=json_out, help="also write the report as JSON")
    p.add_argument("--log-level", default=None)
    add_zenoh_args(p)
    return p


def ask(session, key: str, timeout: float = 60.0, **req) -> dict:
    replies = list(session.get(key, payload=json.dumps(req), timeout=timeout))
    if not replies:
        raise CalibrationError(f"no reply on {key}: is the sleeve agent running and reachable?")
    r = replies[0]
    if r.ok is None:
        raise CalibrationError(f"{key}: error reply {r.err.payload.to_bytes().decode(errors='replace')}")
    doc = json.loads(r.ok.payload.to_bytes())
    if not doc.get("ok"):
        raise CalibrationError(f"sleeve refused {req.get('action')}: {doc.get('error')}")
    return doc


def wait_recorded(session, key: str, gesture: str | None) -> None:
    """Until the sleeve has the recording it is making; a progress bar for a prompted gesture."""
    with tqdm(total=100, desc=f"hold {gesture}", unit="%", file=sys.stderr, leave=False,
              disable=gesture is None) as bar:
        while True:
            st = ask(session, key, action="status")
            bar.n = int(100 * st["progress"])
            bar.refresh()
            if not st["recording"]:
                return
            time.sleep(0.1)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    setup_logging(args.log_level)
    seconds = 2.0 if args.one_shot else args.seconds
    key = Keys(args.namespace).sleeve_calibration(args.sleeve)
    session = ZenohSettings.from_args(args).open()
    try:
        start = ask(session, key, timeout=10.0, action="start")
        gestures = [g.strip() for g in args.gestures.split(",")] if args.gestures else start["gestures"]
        for i, g in enumerate(gestures, 1):
            print(f"[{i}/{len(gestures)}] get ready: {g}", file=sys.stderr)
            rest_s = args.countdown - start.get("reaction_s", 0.0) - REST_LEAD_S
            if not args.one_shot and "rest" in start and rest_s > 0:
                ask(session, key, action="record", gesture=start["rest"], seconds=rest_s)
            for n in range(args.countdown, 0, -1):
                print(f"  {n} ...", file=sys.stderr, flush=True)
                time.sleep(1.0)
            wait_recorded(session, key, None)
            print(f"  now: {g}", file=sys.stderr, flush=True)
            rec = ask(session, key, action="record", gesture=g, seconds=seconds)
            time.sleep(rec.get("reaction_s", 0.0))
            wait_recorded(session, key, g)
        print("training on the sleeve ...", file=sys.stderr)
        req = {"action": "train", "one_shot": args.one_shot, "adapt": args.adapt}
        if args.classifier:
            req["classifier"] = args.classifier
        done = ask(session, key, timeout=300.0, **req)
    except CalibrationError as e:
        print(f"sleevelink calibrate: {e}", file=sys.stderr)
        return 2
    finally:
        session.close()
    report = done["report"]
    print(f"model {done['model_id']} stored on the sleeve host at {done['path']}")
    print(report_text(report))
    confusion_figure(args.png, report["confusion"], report["classes"], report.get("cv_accuracy"))
    print(f"confusion matrix saved to {args.png}")
    if args.json:
        write_json(args.json, done)
    return 0
