"""The shortened field day end to end, every step asserted (conftest's ``short_run``: the installed copy's run)."""

import json
import subprocess

import pytest
from mcap.reader import make_reader

from sleevelink.demo import build_manifest
from sleevelink.demo_checks import CHECKS
from sleevelink.manifest import load_manifest
from sleevelink.scenario import load_scenario
from tests.conftest import ROOT, SLEEVELINK, unless_starved

SHORT = ROOT / "deploy" / "scenarios" / "field-day-short.yaml"


def test_every_step_is_judged_and_no_agent_crashes(short_run):
    """What holds on any machine: the run completes, each of the scenario's steps is judged."""
    done, report, out = short_run
    log = (out / "agents.log").read_text()
    assert len(report["steps"]) == len(load_scenario(SHORT, set(CHECKS)).steps)
    assert not report["crashed_agents"], f"{report['crashed_agents']}\n{log[-3000:]}"


def test_every_step_passes(short_run):
    done, report, out = short_run
    unless_starved(report)
    log = (out / "agents.log").read_text()
    failed = [s for s in report["steps"] if not s["ok"]]
    assert not failed, f"{failed}\n{done.stdout[-3000:]}\n{log[-3000:]}"


def test_report_has_classification_and_latency(short_run):
    _, report, _ = short_run
    c = report["classification"]
    assert c["decisions"] > 500 and 0.5 < c["accuracy"] <= 1.0
    assert sum(sum(row.values()) for row in c["counts"].values()) == c["decisions"]
    for k in ("latency_ms", "zenoh_3hop_ms"):
        assert report[k]["n"] > 50
        assert 0 < report[k]["p50"] <= report[k]["p95"] <= report[k]["p99"]


def test_report_carries_the_deadman_and_the_machine(short_run):
    """The figures that say whether the run held on this machine, at the report's top level."""
    done, report, _ = short_run
    behind = report["sleeve_behind_sample_clock_ms"]  # the head of the control path, from its own status
    assert 0 <= behind["now"] <= behind["max"]
    unless_starved(report)
    # a deadman stop while the operator holds a commanding gesture is the control path failing
    assert report["false_deadman_stops"] == 0, report["deadman"]
    assert report["ok"] and done.returncode == 0, done.stdout[-2000:]
    assert report["deadman_stops"] == len(report["deadman"]) >= report["false_deadman_stops"]
    lat, hop = report["latency_ms"], report["zenoh_3hop_ms"]
    assert report["latency_ratio_p99"] == round(lat["p99"] / hop["p99"], 2)
    assert len(report["load_average"]) == 3 and all(x >= 0 for x in report["load_average"])
    assert len(report["yardstick_pybullet_steps_per_s"]) == 2 and min(report["yardstick_pybullet_steps_per_s"]) > 0


def test_a_deadman_stop_is_false_only_inside_held_gestures():
    from sleevelink.demo import _covered
    held = [(1.0, 2.0), (2.0, 3.0), (4.0, 5.0)]   # two gestures back to back, then rest, then one more
    assert _covered(held, 1.2, 2.9)               # across the two held gestures
    assert not _covered(held, 2.5, 4.2)           # the rest between them: the operator let go
    assert not _covered(held, 0.5, 1.5)           # before the gesture began
    assert _covered(held, 4.0, 5.0) and not _covered(held, 4.5, 5.5)


def test_recording_holds_the_run(short_run):
    _, report, _ = short_run
    with open(report["mcap"][0], "rb") as f:
        summary = make_reader(f).get_summary()
    topics = {c.topic for c in summary.channels.values()}
    for key in ("sleevelink/sleeve/s1/gesture", "sleevelink/robot/rover1/cmd", "sleevelink/robot/hand1/state",
                "sleevelink/robot/arm1/perception", "sleevelink/interpreter/i1/state"):
        assert key in topics
    calibration = "sleevelink/sleeve/s1/calibration"  # the sleeve's report, JSON, kept as an attachment too
    assert {c.topic for c in summary.channels.values() if c.message_encoding != "msgpack"} == {calibration}
    with open(report["mcap"][0], "rb") as f:
        reports = [json.loads(a.data) for a in make_reader(f).iter_attachments() if a.name.startswith("calibration/s1/")]
    assert reports and "fist" in reports[-1]["emg_levels"]  # the grasp's calibration travels with the run
    assert report["rrd"] and report["rrd"].endswith(".rrd")


def test_every_run_calibrates_afresh(tmp_path):
    """A second run into the same --out found the first run's model, skipped calibration and
    so started the timeline 78 s earlier on the sleeve's sample clock: the IMU yaw drift the
    heading re-zero step expects was not there, and the step failed."""
    scenario = load_scenario(ROOT / "deploy" / "scenarios" / "field-day.yaml", set(CHECKS))
    manifest = load_manifest(build_manifest(scenario, tmp_path, 7447, "t"))
    sleeve = next(a for a in manifest.agents if a.service == "sleeve")
    assert "--recalibrate" in sleeve.args and "--model-dir" in sleeve.args


def test_bad_scenario_is_named(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("operator: {timeline: [{gesture: rest, duration_s: 1, step: a}]}\n"
                   "steps: [{name: a, check: teleport}]\n")
    done = subprocess.run([*SLEEVELINK, "demo", "--scenario", str(bad)], cwd=ROOT, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2
    assert "steps[0].check: 'teleport' is not one of" in done.stderr


def test_a_bad_closed_loop_is_named(tmp_path):
    from sleevelink.demo import closed_loops
    from sleevelink.scenario import ScenarioError
    for loop, why in (("{experiment: juggle, method: PG}", "closed_loop.experiment: 'juggle' is not one of"),
                      ("{experiment: pick-place, method: VJ}", "closed_loop.method: 'VJ' is not one of MM, PG")):
        bad = tmp_path / "bad.yaml"
        bad.write_text("operator: {timeline: [{gesture: rest, duration_s: 1, step: a}]}\n"
                       f"closed_loop: {loop}\nsteps: [{{name: a, check: selected, robot: arm1}}]\n")
        with pytest.raises(ScenarioError, match=why):
            load_scenario(bad, set(CHECKS), closed_loops())


def test_the_field_day_ends_with_a_closed_loop_step():
    """make demo's scenario closes the loop once: a simulated operator picks and places the cube,
    reacting to what it sees; the step is labelled as a simulated operator's and says how it ran."""
    from sleevelink.demo import closed_loop, closed_loops
    scenario = load_scenario(ROOT / "deploy" / "scenarios" / "field-day.yaml", set(CHECKS), closed_loops())
    assert scenario.closed_loop is not None
    trial, step = closed_loop(scenario.closed_loop)
    assert step["ok"] and step["check"] == "closed_loop" and "simulated operator" in step["name"], step
    assert trial["operator"] == "simulated operator" and "not over Zenoh" in trial["execution"]
    assert trial["placement_error_m"] < 0.05 and trial["decision_error_rate"] > 0, trial


def test_a_deadman_stop_is_false_only_when_the_held_gesture_was_read_right():
    """A stop while the operator held a commanding gesture and the commands went on after it is
    the control path's fault only if every decision of that time named the held gesture; a
    misread window in it means the classifier stopped the commands and the deadman did its job."""
    from protocol.keys import Keys
    from protocol.messages import GestureDecision, RobotCommand, RobotEvent
    from sleevelink.demo import deadman_stops
    from sleevelink.demo_checks import Record

    scenario = load_scenario(ROOT / "deploy" / "scenarios" / "field-day.yaml", set(CHECKS))
    a, b, gesture = next(s for s in scenario.gesture_spans() if s[2] != "rest" and s[1] - s[0] > 3.0)
    k, ms = Keys(), 1_000_000
    t_stop = int((a + 2.0) * 1e9)  # the deadman runs out 2 s into the held gesture

    def records(misread: bool) -> list:
        fist, wrong = 1, 2
        out = [Record(0, k.sleeve_gesture("s1"), GestureDecision(
            t_ns=t, class_index=wrong if misread and t == t_stop - 100 * ms else fist, label=fist))
            for t in range(t_stop - 600 * ms, t_stop + 25 * ms, 25 * ms)]
        out.append(Record(0, k.robot_cmd("arm1"), RobotCommand(t_ns=t_stop - 700 * ms, ctype="MM", name="ee")))
        out.append(Record(0, k.robot_event("arm1"), RobotEvent(t_ns=t_stop, event="deadman", data={"age_ms": 650.0})))
        out.append(Record(0, k.robot_cmd("arm1"), RobotCommand(t_ns=t_stop + 10 * ms, ctype="MM", name="ee")))
        return out

    [read_right] = deadman_stops(records(False), scenario, 0, 240.0)
    [misread] = deadman_stops(records(True), scenario, 0, 240.0)
    assert read_right["false"] and read_right["misread_windows"] == 0, gesture
    assert not misread["false"] and misread["misread_windows"] == 1
