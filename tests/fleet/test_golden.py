"""Replay-based tests: the real sleeve and interpreter cores over the golden recording, offline.

tests/data/golden_s1.mcap was made by `python -m sleevelink.golden` (the project's
own recorder over a scripted run of the real agents); re-record it when the
protocol or a core's intended behaviour changes.
"""

from __future__ import annotations

from dataclasses import replace as replace_set
from pathlib import Path

import pytest
from msgspec.structs import replace

from fleet.replay_check import replay_check
from interpreter.config import DEFAULT_FILE, load_config
from interpreter.core import Interpreter
from protocol.keys import Keys
from protocol.messages import GestureDecision, RobotCommand
from sleeve_edge import model_store
from sleeve_edge.core import EdgeCore
from sleeve_edge.force import ForceRange

DATA = Path(__file__).resolve().parents[1] / "data"
GOLDEN = str(DATA / "golden_s1.mcap")
K = Keys("golden")


def sleeve_step(core: EdgeCore):
    def step(_key, msg):
        return [(K.sleeve_gesture("s1"), d) for d in core.step(msg)]
    return step


def interpreter_step(core: Interpreter):
    def step(_key, msg):
        out = []
        for (kind, target), m in core.step(msg):
            key = {"cmd": K.robot_cmd, "feedback": K.sleeve_feedback}.get(kind)
            if key is not None:  # its state is also published by a wall-clock timer: not compared
                out.append((key(target), m))
        return out
    return step


def edge_core() -> EdgeCore:
    return EdgeCore(model_store.load(DATA / "golden_model" / "s1"))


def test_sleeve_core_reproduces_every_recorded_decision():
    rep = replay_check(GOLDEN, sleeve_step(edge_core()), inputs=[K.sleeve_emg("s1"), K.sleeve_imu("s1")],
                       outputs=[K.sleeve_gesture("s1")])
    assert rep.ok, rep.describe()
    assert rep.recorded[K.sleeve_gesture("s1")] >= 100


def test_interpreter_core_reproduces_every_recorded_command():
    core = Interpreter(load_config(DEFAULT_FILE), iid="i1", sleeve="s1")
    rep = replay_check(GOLDEN, interpreter_step(core), inputs=[K.sleeve_gesture("s1"), K.sleeve_imu("s1")],
                       outputs=[f"{K.namespace}/robot/*/cmd", K.sleeve_feedback("s1")])
    assert rep.ok, rep.describe()
    assert rep.recorded[K.robot_cmd("rover1")] >= 20


def test_a_changed_parameter_is_caught():
    """Perturb one parameter of each core; the check must report mismatches and name the field."""
    model = model_store.load(DATA / "golden_model" / "s1")
    f = model.force
    model.force = ForceRange(f.classes, f.rho_min, f.rho_max * 1.1)  # seed 000 eq. 1's upper bound, 10 % up
    core = EdgeCore(model)
    rep = replay_check(GOLDEN, sleeve_step(core), inputs=[K.sleeve_emg("s1")], outputs=[K.sleeve_gesture("s1")])
    assert not rep.ok
    assert {m.field for m in rep.mismatches} == {"rho_norm", "rho_max"}, rep.describe()  # both carry the bound

    cfg = load_config(DEFAULT_FILE)
    rep = replay_check(GOLDEN, interpreter_step(Interpreter(cfg, iid="i1", sleeve="s1")),
                       inputs=[K.sleeve_gesture("s1"), K.sleeve_imu("s1")], outputs=[f"{K.namespace}/robot/*/cmd"],
                       ignore=["args"])
    assert rep.ok, rep.describe()  # the same run, commands compared without their arguments
    rules = tuple(replace(r, speed=(0.2, 1.0)) if r.ctype == "VJ" and r.gesture == "fist" else r
                  for r in cfg.sets["rover1"].rules)  # a faster minimum speed for fist -> forward
    cfg.sets["rover1"] = replace_set(cfg.sets["rover1"], rules=rules)
    rep = replay_check(GOLDEN, interpreter_step(Interpreter(cfg, iid="i1", sleeve="s1")),
                       inputs=[K.sleeve_gesture("s1"), K.sleeve_imu("s1")], outputs=[f"{K.namespace}/robot/*/cmd"])
    assert not rep.ok and {m.field for m in rep.mismatches} == {"args"}, rep.describe()


def test_golden_recordings_stay_small():
    assert sum(p.stat().st_size for p in DATA.glob("*.mcap")) < 600_000


@pytest.mark.parametrize("msg", [GestureDecision(t_ns=1, class_name="fist"), RobotCommand(t_ns=1)])
def test_compare_names_the_field(msg):
    from fleet.replay_check import compare
    other = replace(msg, t_ns=2)
    [m] = compare("k", 0, msg, other, set(), 0.0)
    assert (m.field, m.recorded, m.produced) == ("t_ns", 1, 2)


def test_floats_agree_to_a_relative_tolerance_only():
    from fleet.replay_check import REL_TOL, compare
    a = GestureDecision(t_ns=1, rho=28.368124163503797)
    assert compare("k", 0, a, replace(a, rho=28.36812416350377), set(), REL_TOL) == []
    [m] = compare("k", 0, a, replace(a, rho=28.3682), set(), REL_TOL)
    assert m.field == "rho"
    assert compare("k", 0, a, replace(a, rho=28.36812416350377), set(), 0.0)  # exact when asked


def test_a_live_interpreter_fed_by_replay_gives_the_recorded_commands(procs, net, test_agent):
    """Replay over Zenoh into a real interpreter process: downstream sees the recording as live data."""
    from fleet.mcap_read import Recording
    from fleet.replay_check import compare
    from protocol.messages import decode
    from tests.conftest import wait_for
    from tests.fleet.conftest import sleevelink, wait_status
    from tests.fleet.test_replay import Collector
    ns = net["ns"]
    probe = test_agent(listen=True)
    sink = Collector(probe, ns)
    procs("interpreter", "--id", "i1", "--sleeve", "s1", "--namespace", ns, "--connect", net["ep"])
    wait_status(probe, "interpreter", "i1", lambda s: s["state"] == "running", timeout=20)
    r = sleevelink("replay", GOLDEN, "--namespace", ns, "--connect", net["ep"], "--speed", "4",
                   "--keys", "golden/sleeve/s1/gesture", "--keys", "golden/sleeve/s1/imu")
    assert r.returncode == 0, r.stderr
    with Recording(GOLDEN) as rec:
        recorded = [decode(m.data) for _c, m in rec.messages(["golden/robot/rover1/cmd"])]
    live = lambda: [decode(d) for k, d, _t in sink.got if k == f"{ns}/robot/rover1/cmd"]  # noqa: E731
    wait_for(lambda: len(live()) >= len(recorded), 10)
    got = live()
    assert len(got) == len(recorded)
    for i, (a, b) in enumerate(zip(recorded, got)):
        assert compare("cmd", i, a, b, {"seq"}, 1e-9) == []
