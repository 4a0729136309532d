"""Intent safety in the interpreter core: the intent filter, the clutch, confirmation before autonomy,
and the lease cues (interpreter/intent.py, interpreter/clutch.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from interpreter.config import ConfigError, load_config
from interpreter.core import MOTION_TYPES, Interpreter
from interpreter.intent import IntentConfig, IntentFilter
from protocol.messages import RobotEvent
from tests.interpreter.interp_stream import STEP_MS, T0, commands, feedback, run, stream
from tests.interpreter.interp_stream import seg as plain_seg


def seg(gesture, ms, **kw):
    """A segment with the muscles clearly active (myo8.yaml's intent gate wants rho_norm >= 0.05)."""
    return plain_seg(gesture, ms, rho_norm=0.5, **kw)


MYO8 = Path(__file__).resolve().parents[2] / "interpreter" / "command_sets" / "myo8.yaml"
MS = 1_000_000
GESTURES = ("wrist_flexion", "wrist_extension", "radial_deviation", "ulnar_deviation", "pronation",
            "supination", "fist")
CONTROLS = """
    clutch:
      engage: {gesture: pronation, pitch_above: 60}
      disengage: {gesture: supination, pitch_above: 60}
      start: disengaged
    confirm:
      types: [PG, SP]
      confirm: {gesture: fist, pitch_at_or_below: -60}
      cancel: {gesture: ulnar_deviation, pitch_at_or_below: -60}
      timeout_ms: 2000
"""


def with_controls(tmp_path: Path, controls: str = CONTROLS) -> Path:
    """myo8.yaml with control poses added to the rover1 set."""
    text = MYO8.read_text().replace("  rover1:\n    robot: rover1\n", "  rover1:\n    robot: rover1\n" + controls, 1)
    path = tmp_path / "myo8-controls.yaml"
    path.write_text(text)
    return path


def motion(outs):
    return [c for c in commands(outs) if c[1] in MOTION_TYPES and c[2] != "stop"]


def every_gesture(pitches=(0.0, -20.0, -70.0), ms=600):
    """Each gesture held at each pitch, rests between: everything the rover1 rules map."""
    segs = []
    for p in pitches:
        for g in GESTURES:
            segs += [seg(g, ms, forearm=(0.0, p, 0.0), rho=(1.0, 3.0), rho_range=(1.0, 3.0)),
                     seg("rest", 200, forearm=(0.0, p, 0.0))]
    return segs


def test_clutch_disengaged_full_gesture_stream_sends_no_motion_command(tmp_path):
    core = Interpreter(load_config(with_controls(tmp_path)), iid="i1")
    msgs = stream(every_gesture())
    outs = run(core, msgs)
    assert core.clutch.state == "disengaged" and core.status()["clutch"] == "disengaged"
    assert motion(outs) == []
    assert core.counts["decisions"] == sum(1 for m in msgs if type(m).__name__ == "GestureDecision")
    # the same stream with the clutch engaged commands plenty: the test can fail
    t = msgs[-1].t_ns
    engage = run(core, stream([seg("pronation", 500, forearm=(0.0, 80.0, 0.0))], t0=t))
    assert core.clutch.state == "engaged"
    assert ("vibration", "clutch engaged: rover1") in [(f.cue, f.text) for f in feedback(engage)]
    live = run(core, stream(every_gesture(), t0=t + 500 * MS))
    kinds = {c[1] for c in motion(live)}
    assert kinds >= {"VJ", "SP", "PG"}
    # disengaging mid-drive stops the stream explicitly, and nothing moves afterwards
    t = t + 500 * MS + sum(s["ms"] for s in every_gesture()) * MS
    outs = run(core, stream([seg("fist", 500), seg("supination", 500, forearm=(0.0, 80.0, 0.0)),
                             *every_gesture(ms=300)], t0=t))
    cmds = commands(outs)
    first_stop = cmds.index(("rover1", "VJ", "stop", {}))
    assert first_stop > 0 and all(c[1:3] == ("VJ", "drive") for c in cmds[:first_stop])
    assert motion([o for o in outs if o[0][0] == "cmd"][first_stop:]) == []
    assert core.clutch.state == "disengaged"


def test_clutch_guard_holds_back_motion_from_every_path(tmp_path):
    core = Interpreter(load_config(with_controls(tmp_path)), iid="i1")
    # nothing reaches the robot even if some path produced a motion command while disengaged
    out = [core._cmd("rover1", "VJ", "drive", {"linear": 0.5, "angular": 0.0}, T0),
           core._cmd("rover1", "VJ", "stop", {}, T0)]
    kept = core._clutch_guard(out)
    assert [m.name for _t, m in kept] == ["stop"] and core.clutch.blocked == 1


def test_unconfirmed_goal_is_sent_pending_and_a_confirm_releases_it(tmp_path):
    core = Interpreter(load_config(with_controls(tmp_path, CONTROLS.replace("start: disengaged",
                                                                            "start: engaged"))), iid="i1")
    outs = run(core, stream([seg("radial_deviation", 500, forearm=(0.0, -30.0, 0.0)), seg("rest", 200)]))
    pg = [c for c in commands(outs) if c[1] == "PG"]
    assert len(pg) == 1 and pg[0][3]["confirm"] == "pending" and pg[0][3]["confirm_timeout_ms"] == 2000
    assert core.status()["pending"]["rover1"]["name"] == "goal"
    assert any("confirm with fist pitch <= -60" in f.text for f in feedback(outs))
    t = T0 + 700 * MS
    outs = run(core, stream([seg("fist", 500, forearm=(0.0, -70.0, 0.0)), seg("rest", 100)], t0=t))
    assert [c[1:3] for c in commands(outs)] == [("CTL", "confirm")]  # the fist pose drives nothing
    assert core.status()["pending"] == {}
    # too late: no confirm leaves, the operator is told
    outs = run(core, stream([seg("pronation", 500, forearm=(0.0, -70.0, 0.0)), seg("rest", 2500),
                             seg("fist", 500, forearm=(0.0, -70.0, 0.0))], t0=t + 600 * MS))
    assert commands(outs)[0][1:3] == ("SP", "u_turn") and commands(outs)[0][3]["confirm"] == "pending"
    assert ("CTL", "confirm") not in [c[1:3] for c in commands(outs)]
    assert any("nothing to confirm" in f.text for f in feedback(outs))
    # cancel: always sent (it aborts a running procedure too)
    outs = run(core, stream([seg("ulnar_deviation", 500, forearm=(0.0, -70.0, 0.0))], t0=t + 5000 * MS))
    assert [c[1:3] for c in commands(outs) if c[2] != "renew"] == [("CTL", "cancel")]


def test_intent_filter_onset_confirmation_latch_and_gates():
    f = IntentFilter(IntentConfig(onset_k=3, onset_n=4), "rest")
    seq = ["fist", "fist", "fist", "fist", "rest", "fist", "pronation", "fist", "fist"]
    got = [f.step(g, 1.0, False, i * 25 * MS) for i, g in enumerate(seq)]
    # 3 of 4 before an onset; rest at once; right after a one-window rest the fists before it still
    # count; a flicker to another gesture starts nothing, and costs the fist its majority for a while
    assert got == ["rest", "rest", "fist", "fist", "rest", "fist", "rest", "rest", "fist"]
    latch = IntentFilter(IntentConfig(hold_ms=60.0), "rest", min_confidence=0.9)
    got = [latch.step(g, c, False, i * 25 * MS) for i, (g, c) in
           enumerate([("fist", 1.0), ("fist", 0.5), ("fist", 0.5), ("fist", 0.5), ("fist", 1.0)])]
    assert got == ["fist", "fist", "fist", "rest", "fist"]   # held 50 ms of doubt, not 75
    cls = IntentFilter(IntentConfig(class_min_confidence={"fist": 0.95}, min_force=0.2), "rest")
    assert cls.step("fist", 0.9, False, 0) == "rest"
    assert cls.step("pronation", 0.9, False, 1) == "pronation"
    assert cls.step("pronation", 1.0, False, 2, force=0.1) == "rest"   # barely active muscles
    assert cls.step("rest", 1.0, False, 3, force=0.0) == "rest"


def test_intent_section_is_validated(tmp_path):
    base = MYO8.read_text()
    base = base[:base.index("intent:")] + base[base.index("robots:"):]  # without the shipped intent section
    path = tmp_path / "bad.yaml"
    path.write_text(base + "\nintent:\n  onset_k: 4\n  onset_n: 3\n")
    with pytest.raises(ConfigError, match="onset_k 4 cannot exceed onset_n 3"):
        load_config(path)
    path.write_text(base + "\nintent:\n  class_min_confidence: {wave: 0.5}\n")
    with pytest.raises(ConfigError, match="gesture 'wave' is not in the vocabulary"):
        load_config(path)
    path.write_text(with_controls(tmp_path, CONTROLS.replace("gesture: fist, pitch_at", "gesture: rest, pitch_at"))
                    .read_text())
    with pytest.raises(ConfigError, match="'rest' is rest, which must never act"):
        load_config(path)


def test_a_refused_lease_is_cued_to_this_operator_only(tmp_path):
    core = Interpreter(load_config(MYO8), iid="i2")
    e = RobotEvent(t_ns=T0, event="lease_refused", detail="VJ drive from i2: leased by i1",
                   data={"holder": "i1", "refused": "i2"})
    outs = core.step(e, "rover1")
    assert [(f.cue, f.text) for f in feedback(outs)] == [("vibration", "rover1 is leased by i1: not yours to command")]
    assert core.status()["leases"] == {"rover1": "refused: leased by i1"}
    other = Interpreter(load_config(MYO8), iid="i3")
    assert feedback(other.step(e, "rover1")) == []
    outs = core.step(RobotEvent(t_ns=T0 + 1, event="lease_granted", data={"holder": "i2"}), "rover1")
    assert core.status()["leases"] == {"rover1": "held"}


def test_an_idle_interpreter_renews_its_lease():
    core = Interpreter(load_config(MYO8), iid="i1")
    outs = run(core, stream([seg("fist", 400), seg("rest", 2600)]))
    renews = [c for c in commands(outs) if c[1:3] == ("CTL", "renew")]
    assert len(renews) == 2  # every lease_renew_ms (1 s) of silence after the last command
    assert STEP_MS == 50
