"""LslSource against real LSL outlets on this machine: an outlet that goes and another that
comes back with the same source id (tests/conftest.py keeps LSL discovery on the machine)."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from sleeve_edge.sources import lsl

# one outlet: waits for the inlet, prints its first sample's time on the project clock, streams
# N samples of 8 channels at 200 Hz in chunks of 10, each stamped with its own time, then exits
OUTLET = r"""
import json, sys, time, pylsl
info = pylsl.StreamInfo("t-lsl", "EMG", 8, 200.0, "float32", "t-lsl-emg")
out = pylsl.StreamOutlet(info, 10)
out.wait_for_consumers(30.0)
offset = time.time_ns() - int(pylsl.local_clock() * 1e9)
t0 = pylsl.local_clock() + 0.05
print(json.dumps({"t0_ns": int(t0 * 1e9) + offset}), flush=True)
for i in range(0, int(sys.argv[1]), 10):
    due = t0 + (i + 9) / 200.0
    if due > pylsl.local_clock():
        time.sleep(due - pylsl.local_clock())
    out.push_chunk([[float(i)] * 8] * 10, due)
"""


def outlet(n: int) -> tuple[subprocess.Popen, callable]:
    p = subprocess.Popen([sys.executable, "-c", OUTLET, str(n)], stdout=subprocess.PIPE, text=True)
    return p, lambda: json.loads(p.stdout.readline())["t0_ns"]


def test_an_outlet_that_comes_back_is_stamped_on_its_own_clock():
    """After a silence the source opens a fresh inlet, so the returning outlet's samples carry
    their own times, not a continuation of the gone outlet's (liblsl's dejitter fit)."""
    a, a_t0 = outlet(200)                              # 1 s of samples
    src = lsl.LslSource("source_id=t-lsl-emg", timeout=20.0)
    b = None
    try:
        first_a = None
        blocks = src.blocks()                          # the first pull subscribes: the outlet starts
        deadline = time.monotonic() + 60
        while a.poll() is None or first_a is None:     # a streams, then exits
            blk = next(blocks)
            if len(blk.samples) and first_a is None:
                first_a, t0 = blk.t_ns, a_t0()
            assert time.monotonic() < deadline
        silent = time.monotonic()
        while time.monotonic() - silent < lsl.REOPEN_AFTER_S + 0.5:
            assert not len(next(blocks).samples)       # nothing while no outlet runs
        assert src.reopened >= 1
        b, b_t0 = outlet(200)                          # it waits for the inlet the polls open
        while not len((blk := next(blocks)).samples):
            assert time.monotonic() < deadline, "the returning outlet never arrived"
        t0_b = b_t0()
        assert abs(first_a - t0) < 50e6                # the first outlet's own first sample
        assert blk.t_ns >= t0_b - 50e6, f"stamped {(t0_b - blk.t_ns) / 1e6:.0f} ms before the outlet began"
        assert blk.samples[0, 0] == 0.0                # from the new outlet's start, not a stale tail
    finally:
        for p in (a, b):
            if p is not None:
                p.kill()
                p.wait()


def test_a_bad_spec_is_one_clear_line():
    with pytest.raises(ValueError, match="expected lsl:PROP=VALUE"):
        lsl.parse_spec("kind=EMG")
