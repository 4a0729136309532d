"""Scripted gesture + imu streams for the interpreter tests (integer ns arithmetic, deterministic)."""

from __future__ import annotations

from protocol.messages import GestureDecision, ImuSample
from sleeve_edge.pitch import PitchBins

T0 = 1_000_000_000_000  # an arbitrary epoch, ns
STEP_MS = 50            # one decision per window step
IMU_MS = 10             # 100 Hz arm angles
SLEEVE_BINS = PitchBins(edges=(-60.0,))  # the sleeve as the shipped command sets expect (--pitch-edges -60)


def seg(gesture: str, ms: int, forearm=(0.0, 0.0, 0.0), upper_arm=(0.0, -90.0, 0.0), rho=(0.0, 0.0),
        rho_range=(0.0, 0.0), **extra) -> dict:
    """One segment: a gesture held for ms milliseconds; rho ramps linearly from rho[0] to rho[1]."""
    return dict(gesture=gesture, ms=ms, forearm=tuple(forearm), upper_arm=tuple(upper_arm),
                rho=rho, rho_range=rho_range, **extra)


def stream(segments: list[dict], t0: int = T0) -> list:
    """IMU samples every IMU_MS and decisions every STEP_MS; a time belongs to the segment (start, end]."""
    out = []
    start = t0
    for s in segments:
        end = start + s["ms"] * 1_000_000
        t = start + IMU_MS * 1_000_000
        while t <= end:
            out.append((t, 0, ImuSample(t_ns=t, forearm=s["forearm"], upper_arm=s["upper_arm"])))
            t += IMU_MS * 1_000_000
        t = start + STEP_MS * 1_000_000
        while t <= end:
            frac = (t - start) / (end - start)
            rho = s["rho"][0] + (s["rho"][1] - s["rho"][0]) * frac
            out.append((t, 1, GestureDecision(
                t_ns=t, class_name=s["gesture"], rho=rho, rho_min=s["rho_range"][0],
                rho_max=s["rho_range"][1], rho_norm=s.get("rho_norm", 0.0), confidence=s.get("confidence", 1.0),
                rejected=s.get("rejected", False), pitch_bin=s.get("pitch_bin", SLEEVE_BINS(s["forearm"][1])),
                reason=s.get("reason", ""))))
            t += STEP_MS * 1_000_000
        start = end
    out.sort(key=lambda x: (x[0], x[1]))  # at one instant the arm angles come first
    return [m for _t, _k, m in out]


def run(core, messages: list, origin: str = "") -> list:
    outs = []
    for m in messages:
        outs.extend(core.step(m, origin))
    return outs


def commands(outs: list) -> list:
    """(robot, ctype, name, args) of every command, in order."""
    return [(target, m.ctype, m.name, m.args) for (kind, target), m in outs if kind == "cmd"]


def feedback(outs: list) -> list:
    return [m for (kind, _t), m in outs if kind == "feedback"]
