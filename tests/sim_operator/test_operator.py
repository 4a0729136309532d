"""The simulated operator: a pure core on message time, a seeded population, and corrections
it makes when it sees the world go wrong (a scripted disturbance), closed through the real
interpreter and robot cores (sleevelink/experiment.py)."""

from __future__ import annotations

import numpy as np
import pytest

from protocol.messages import Perception, RobotState
from sim_operator.core import LINK_M, Operator, Scheme, Task, arm_angles
from sim_operator.population import LEVELS, draw
from sleevelink.experiment import PerfectKeys, path_trial, pick_place_trial

SCHEME = Scheme({"move": "wrist_flexion", "open": "wrist_extension", "close": "fist", "scan": "ulnar_deviation",
                 "pick": "radial_deviation"}, (-0.8, 0.0, 1.4), (1.4, 0.0, 0.9))


def test_population_is_seeded_and_levels_differ():
    a, b = draw(np.random.default_rng(3)), draw(np.random.default_rng(3))
    assert a == b
    n, e = draw(np.random.default_rng(0), "novice"), draw(np.random.default_rng(0), "experienced")
    assert n.reaction_s > e.reaction_s and n.pointing_noise_deg > e.pointing_noise_deg
    with pytest.raises(ValueError, match="operator level"):
        draw(np.random.default_rng(0), "expert")
    assert set(LEVELS) == {"novice", "experienced"}


def test_arm_angles_reach_the_hand():
    from protocol.frames import direction
    hand = np.array([0.35, -0.1, -0.2])
    fa, ua = arm_angles(hand)
    got = LINK_M * (direction(ua[1], ua[2]) + direction(fa[1], fa[2]))
    assert np.allclose(got, hand, atol=1e-6)


def test_the_operator_reads_the_fsm_state_off_the_screen_and_sets_the_mode_it_wants():
    """Seed 002 §2.3.3: the screen shows the FSM's state. Wanting fine translation while it shows a
    coarse motion running (a misread G11 in Idle, then an axis gesture), the operator pauses (G9),
    switches to fine (G11), and stops once the screen, seen late, shows Idle/fine-translation; a
    screen that differs from the mode it last set is logged as a correction."""
    from protocol.fsm_state import COARSE, FINE, TRANSLATION
    from protocol.messages import InterpreterState
    from sim_operator.core import fsm_set
    roles = {"G9": "fist", "G10": "wrist_extension", "G11": "pinch"}
    p = draw(np.random.default_rng(2), "experienced")
    op = Operator(p, Scheme(roles, (-0.8, 0.0, 1.4), (1.4, 0.0, 0.9)), Task("t", fsm_states=True), "MM", seed=2)
    op.fsm_set_to = (TRANSLATION, FINE)
    op._plan = fsm_set(op, TRANSLATION, FINE)
    t, dt, made = 10**12, 10**7, []
    op.step(InterpreterState(t_ns=t, fsm_state="Translate/coarse-translation"))
    for _ in range(1000):
        t += dt
        gesture = op.act(t)[0].gesture
        if gesture != "rest" and (not made or made[-1] != gesture):
            made.append(gesture)
            if gesture == "pinch":      # the interpreter took G9 then G11: the screen says so
                op.step(InterpreterState(t_ns=t, fsm_state="Idle/fine-translation"))
        if op.log.done:
            break
    assert made == ["fist", "pinch"] and op.log.done, made
    assert op.fsm_set_to == (TRANSLATION, FINE)
    assert op.log.corrections == [op.log.corrections[0]] and \
        "the screen shows Translate/coarse-translation; G11 to set it" in op.log.corrections[0]
    # the screen showing what is wanted: nothing to do
    op2 = Operator(p, Scheme(roles, (-0.8, 0.0, 1.4), (1.4, 0.0, 0.9)), Task("t", fsm_states=True), "MM", seed=2)
    op2._plan = fsm_set(op2, TRANSLATION, COARSE)
    op2.step(InterpreterState(t_ns=t, fsm_state="Idle/coarse-translation"))
    op2.act(t + 10**9)
    assert op2.log.done and not op2.log.corrections


def _arm_operator(frames: tuple[str, str], plan, fsm_states: bool = False) -> Operator:
    """An operator at arm1's screen, each FSM role G1..G12 made by a gesture of that name, whose
    plan waits until the screen shows the tool and the FSM's state, then runs ``plan(op)``."""
    from sim_operator.core import REST_ARM, Intent
    op = Operator(draw(np.random.default_rng(2), "experienced"),
                  Scheme({f"G{i}": f"G{i}" for i in range(1, 13)}, (-0.8, 0.0, 1.4), (1.4, 0.0, 0.9)),
                  Task("scripted", robot="arm1", frames=frames, R_CB=tuple(map(tuple, np.eye(3))), fsm_states=fsm_states),
                  "MM", seed=2)

    def go():
        while op.look("robot:arm1") is None or op.fsm_seen() is None:
            yield Intent(op.scheme.rest, *REST_ARM)
        yield from plan(op)
    op._plan = go()
    return op


def test_a_coarse_motion_seen_going_the_wrong_way_is_stopped_at_once():
    """Hybrid_All coarse mode: one onset starts a sustained motion that runs until G9. The sleeve
    misreads the direction, and the tool goes away from the goal; the operator sees it, makes
    no second onset and pauses (G9) within about a second, instead of waiting COARSE_WAIT_S
    for an axis that will never arrive."""
    from protocol.messages import InterpreterState
    from sim_operator.core import COARSE_WAIT_S, coarse_moves
    x, goal = 0.3, np.array([0.6, 0.0, 0.3])
    op = _arm_operator(("C", "C"), lambda op: coarse_moves(op, goal), fsm_states=True)
    t, dt, screen, speed, made = 10**12, 2 * 10**7, "Idle/fine-translation", 0.0, []
    for _ in range(round(COARSE_WAIT_S * 2 / 0.02)):
        op.step(RobotState(t_ns=t, kind="arm", pose=(x, 0.0, 0.3, np.pi, 0.0, 0.0)), "arm1")
        op.step(InterpreterState(t_ns=t, fsm_state=screen))
        t += dt
        g = op.act(t)[0].gesture
        if op.log.done:
            break
        if g != "rest" and (not made or made[-1] != g):
            made.append(g)
            screen, speed = {"G11": ("Idle/coarse-translation", 0.0), "G1": ("Translate/coarse-translation", -0.05),
                             "G9": ("Idle/coarse-translation", 0.0)}.get(g, (screen, speed))
        x += speed * dt / 1e9                                  # +x asked, read as -x: it goes away
    assert made[:3] == ["G11", "G1", "G9"], made             # one onset of G1, then the pause
    assert 0.3 - 0.09 < x < 0.3 - 0.03, x                    # stopped 3-9 cm the wrong way, not 75 cm
    assert any("goes away from the goal; G9" in c for c in op.log.corrections), op.log.corrections


def _turn_with_fine_rotations(w_T) -> tuple[list[str], float, float]:
    """A fine turn by ``w_T`` (rotation vector in {T}) against a tool that turns about its own
    axes while a rotation gesture is held: the gestures held in turn, the largest angle between
    the tool and the shortest turn (the geodesic) on the way, and the error at the end."""
    from scipy.spatial.transform import Rotation, Slerp

    from protocol.messages import InterpreterState
    from sim_operator.core import ROTATION_ROLES, fine_moves
    start = R = Rotation.from_euler("x", np.pi)                  # pointing down
    goal = start * Rotation.from_rotvec(w_T)
    op = _arm_operator(("C", "T"), lambda op: fine_moves(op, 1, goal))
    axis_of = {g: (axis, sign) for (axis, sign), g in ROTATION_ROLES.items()}
    shortest = Slerp([0.0, 1.0], Rotation.concatenate([start, goal]))(np.linspace(0.0, 1.0, 200))
    t, dt, held, away = 10**12, 2 * 10**7, [], 0.0
    for _ in range(20000):
        yaw, pitch, roll = R.as_euler("ZYX")
        op.step(RobotState(t_ns=t, kind="arm", pose=(0.5, 0.0, 0.3, roll, pitch, yaw)), "arm1")
        op.step(InterpreterState(t_ns=t, fsm_state="FineTune/fine-rotation"))
        t += dt
        gesture = op.act(t)[0].gesture
        if op.log.done:
            break
        if gesture in axis_of:
            axis, sign = axis_of[gesture]
            R = R * Rotation.from_rotvec(np.eye(3)[axis] * sign * 0.3 * dt / 1e9)   # 0.3 rad/s about the tool's axis
            away = max(away, float(np.min((shortest * R.inv()).magnitude())))
            if not held or held[-1] != gesture:
                held.append(gesture)
    return held, away, float((goal * R.inv()).magnitude())


def test_a_turn_about_two_axes_takes_them_in_turns_near_the_shortest_turn():
    """Rotations do not commute: turning about one axis of {T} all the way, then the other, takes
    the tool far off the shortest turn (and an arm's wrist toward its limits; seed 002's side grasp
    is such a turn). The operator lets an axis go once another's error is the larger by
    TURN_SWITCH, so the turn goes in steps near the shortest one; a one-axis turn is one hold."""
    from sim_operator.core import FSM_TOL_RAD
    held, away, left = _turn_with_fine_rotations([1.2, 0.0, 1.0])
    assert left < FSM_TOL_RAD and held[:3] == ["G1", "G7", "G1"], held
    assert away < 0.65, away        # 0.54 rad; each axis all the way (TURN_SWITCH 0) 0.80
    held, away, left = _turn_with_fine_rotations([0.0, 0.0, -0.5])
    assert held == ["G8"] and left < FSM_TOL_RAD and away < 0.05, (held, away)


def test_the_operator_sees_late():
    p = draw(np.random.default_rng(1), "experienced")
    op = Operator(p, SCHEME, Task("t", robot="arm1", target="cube"), "MM", seed=1)
    t0 = 10**12
    op.step(Perception(t_ns=t0, objects=({"id": "cube", "cls": "cube", "position": (0.5, 0, 0.02),
                                          "size": (0.04,) * 3},)))
    op.step(RobotState(t_ns=t0, kind="arm", pose=(0.4, 0, 0.3, 0, 0, 0)), "arm1")
    op.act(t0)
    assert op.look("object:cube") is None                       # not yet: perception delay
    op.act(t0 + int((p.perception_delay_s + 0.01) * 1e9))
    seen = op.look("object:cube")
    assert seen is not None and np.linalg.norm(seen - (0.5, 0, 0.02)) < 0.05 and not np.allclose(seen, (0.5, 0, 0.02))


@pytest.fixture(scope="module")
def pg_trial():
    return pick_place_trial("PG", 7, "perfect")


def test_a_pick_place_trial_repeats_exactly(pg_trial):
    again = pick_place_trial("PG", 7, "perfect")
    assert again == pg_trial
    assert pg_trial["success"] and pg_trial["attempts"] == 1, pg_trial


def test_the_operator_corrects_a_pushed_object(pg_trial):
    """Just after the operator lets go on the spot, the cube is pushed 8 cm away: the operator
    sees it is off the spot, picks it up again and puts it back (a second attempt)."""
    r = pick_place_trial("PG", 7, "perfect", disturb=(0.0, 0.08))
    assert r["attempts"] == 2 and r["corrections"], r
    assert r["success"] and r["placement_error_m"] < 0.03, r
    assert r["time_s"] > pg_trial["time_s"]


def test_the_operator_steers_back_after_a_shove():
    undisturbed = path_trial("keyboard", 3, "perfect")
    r = path_trial("keyboard", 3, "perfect", disturb=(4.0, (0.0, 0.6)))
    assert undisturbed["success"] and r["success"], (undisturbed, r)
    assert r["time_s"] > undisturbed["time_s"]                 # it had to come back to the path


class FaultyKeys(PerfectKeys):
    """Perfect decisions with scripted sleeve faults: the first press of each gesture in ``miss``
    is not seen (decided as rest), and ``glitch`` (from_s, to_s, gesture) is decided instead of
    whatever the operator forms in that span of the trial."""

    def __init__(self, miss=(), glitch=None):
        super().__init__()
        self.miss, self.glitch = set(miss), glitch
        self.t0 = self.missing = None

    def step(self, gesture, t_ns, imu):
        self.t0 = self.t0 or t_ns
        if self.missing is not None and gesture != self.missing:
            self.miss.discard(self.missing)
            self.missing = None
        if gesture in self.miss:
            self.missing, gesture = gesture, "rest"
        if self.glitch and self.glitch[0] <= (t_ns - self.t0) / 1e9 < self.glitch[1]:
            gesture = self.glitch[2]
        return super().step(gesture, t_ns, imu)


def test_the_operator_presses_again_when_the_robot_does_not_react(pg_trial):
    """The sleeve misses the first scan and the first pick: the operator sees nothing happen
    within a moment, makes each gesture again, and still succeeds at the first attempt."""
    r = pick_place_trial("PG", 7, FaultyKeys(miss=("ulnar_deviation", "radial_deviation")))
    again = [c for c in r["corrections"] if "did nothing; again" in c]
    assert len(again) == 2 and "scan" in again[0] and "pick" in again[1], r["corrections"]
    assert r["success"] and r["attempts"] == 1, r
    # no detour: within the two presses' cost of the undisturbed trial. Not necessarily slower than
    # it: the later scan and pick start the arm from other states, and this one trial's grasp can
    # go quicker than the undisturbed one's (27.65 against 28.05 s on myo8.yaml's 2026-12-20 defaults)
    assert abs(r["time_s"] - pg_trial["time_s"]) < 10, (r["time_s"], pg_trial["time_s"])


def test_the_operator_opens_a_misread_closed_gripper_before_going_down():
    """A misread fist closes the gripper on the way to the cube: the operator sees it closed
    over the cube, opens it, and only then goes down (a closed gripper pushes the cube away)."""
    r = pick_place_trial("MM", 7, FaultyKeys(glitch=(3.0, 3.6, "fist")))
    assert any("gripper is closed" in c for c in r["corrections"]), r["corrections"]
    assert r["success"] and r["attempts"] == 1 and r["placement_error_m"] < 0.03, r


def test_the_fsm_picks_and_places_with_g12():
    """Seed 002's FSM on the pick-place task: Hybrid_All translation (coarse, then fine) over the
    cube and down, G12 closes, carry, G12 opens; with exact decisions it lands on the spot."""
    r = pick_place_trial("FSM", 7, "perfect")
    assert r["success"] and r["attempts"] == 1 and r["placement_error_m"] < 0.03, r
    assert r["translational_path_m"] > 0.5, r                # it travelled there and back by FSM deltas


def test_a_recorded_dataset_cannot_drive_the_fsm():
    from sleevelink.experiment import TRIALS, make_emg, skipped
    methods = TRIALS["pick-place"][0]
    assert set(skipped(methods, "dataset:/data")) == {"FSM"} and "twelve" in skipped(methods, "dataset:/d")["FSM"]
    assert skipped(methods, "sim") == {} and skipped(methods, "dataset:/d", ("FSM",)) == {}
    assert set(skipped(TRIALS["path"][0], "dataset:/d")) == {"table1"}   # seed 000's 16-gesture set
    with pytest.raises(SystemExit, match="needs the biosleeve16 vocabulary"):
        make_emg("dataset:/data", 0, "biosleeve16")


@pytest.fixture(scope="module")
def bottle_trial():
    from sleevelink.experiment import fsm_trial
    return fsm_trial("Hybrid_All", 0, "perfect", 3)


def test_the_hand_takes_the_bottle_from_the_side_and_places_it_turned(bottle_trial):
    """Seed 002 task 3: the dexterous hand turns to a side grasp over the bottle, closes round it,
    carries it to B turned by 30° about the vertical (FSM_TURN), and lets go with the bottle standing there."""
    r = bottle_trial
    assert r["success"] and r["attempts"] == 1 and not r["failures"], r
    assert r["placement_error_m"] < 0.03 and r["goal_error_rad"] < 0.1, r
    assert r["rotational_path_rad"] > 2.5, r        # the side grasp is a turn of about 150° from pointing down


def test_a_missed_mode_switch_is_seen_and_made_again():
    """Seed 002 task 1: the sleeve misses the first G10 (translation -> rotation, for the turn at
    B): the screen still shows fine translation (seed 002 §2.3.3's display of the FSM's state);
    the operator reads it, makes G10 again before the first rotation gesture, and goes on."""
    from sleevelink.experiment import fsm_trial
    perfect = fsm_trial("Hybrid_All", 0, "perfect", 1)
    r = fsm_trial("Hybrid_All", 0, FaultyKeys(miss=("middle_flex",)), 1)
    assert not any("screen shows" in c for c in perfect["corrections"]), perfect["corrections"]
    assert any("the screen shows Idle/fine-translation; G10 again" in c for c in r["corrections"]), r["corrections"]
    assert r["success"] and r["attempts"] == 1, r
    assert r["time_s"] > perfect["time_s"], (r["time_s"], perfect["time_s"])


def test_rover_a_crosses_the_bridge_on_rover_b():
    """Seed 000 §V's bridge: rover B is in the gap; the operator drives rover A across by VJ onto
    deck_east, and it never drops off a ledge."""
    from sleevelink.experiment import field_trial
    r = field_trial("VJ", 0, "perfect", "bridge")
    assert r["task"] == "field: bridge" and r["success"] and r["falls"] == 0 and r["collisions"] == 0, r
    assert r["trajectory_xy"][-1][0] > 3.42 + 0.3, r["trajectory_xy"][-1]   # on deck_east, past the gap


def test_trials_in_parallel_processes_give_the_same_report():
    """--jobs runs trials in processes of their own: each is seeded and owns its physics, so the
    trials come back the same and in the same order."""
    from sleevelink.experiment import run
    one, two = (run("field", 1, "perfect", 0, ("VJ",), jobs=j)["trials"] for j in (1, 2))
    assert [t["task"] for t in one] == ["field: obstacle course", "field: bridge"]
    assert one == two


def test_fsm_frames_report_lays_out_seed_002_table_1():
    """The fsm-frames report puts our mean (sd) per method beside the paper's people, per task
    and metric, with both ANOVAs and the method of lowest mean."""
    from sleevelink.experiment import FSM_METHOD_NAMES, TABLE1, fsm_task_name, report
    rows = [{"task": fsm_task_name(1), "method": m, "seed": i, "success": True, "time_s": t + i,
             "translational_path_m": 1.0 + 0.1 * i, "rotational_path_rad": 0.6}
            for m, t in (("Hybrid_All", 70.0), ("Base", 80.0)) for i in range(3)]
    rep = report("fsm-frames", 3, "perfect", 0, rows)
    time_row = next(r for r in rep["table1"] if r["task"] == fsm_task_name(1) and r["metric"] == "time_s")
    assert time_row["ours"]["Hybrid_All"]["mean"] == 71.0 and time_row["ours"]["Base"]["sd"] == 1.0
    assert time_row["lowest"] == "Hybrid_All" and time_row["ours_F"] > 100
    paper = TABLE1[(1, "time_s")]
    assert [time_row["paper"][m]["mean"] for m in FSM_METHOD_NAMES] == [mu for mu, _sd in paper[0]]
    assert time_row["paper_F"] == 7.67 and "people" in time_row["paper_source"]
    assert {r["task"] for r in rep["table1"]} == {fsm_task_name(1)}      # only the tasks that ran


def test_fsm_frames_report_says_where_hybrid_all_is_not_fastest_and_with_what_figures():
    """Where another method's mean time is lower, the report names the task and gives the
    figures behind it: here one Hybrid_All trial of three fails at the 300 s timeout and the
    classifier misreads more of its windows, while its successful trials are the faster."""
    from sleevelink.experiment import fsm_task_name, report
    def trial(task, method, i, t, ok=True, misread=0.1):
        return {"task": fsm_task_name(task), "method": method, "seed": i, "success": ok, "time_s": t,
                "attempts": 1 if ok else 3, "decision_error_rate": misread, "translational_path_m": 1.0 + i,
                "rotational_path_rad": 0.5}
    rows = [trial(1, "Hybrid_All", i, 70.0 + i) for i in range(3)] + [trial(1, "Base", i, 80.0) for i in range(3)]
    rows += [trial(3, "Hybrid_All", 0, 300.0, ok=False, misread=0.2), trial(3, "Hybrid_All", 1, 60.0, misread=0.2),
             trial(3, "Hybrid_All", 2, 60.0, misread=0.2)] + [trial(3, "Base", i, 90.0) for i in range(3)]
    rep = report("fsm-frames", 3, "perfect", 0, rows)
    [row] = rep["hybrid_all_not_fastest"]                      # task 1: Hybrid_All is fastest, not named
    assert row["task"] == fsm_task_name(3) and row["fastest"] == "Base"
    ha, base = row["figures"]["Hybrid_All"], row["figures"]["Base"]
    assert ha["time_s"] == 140.0 and base["time_s"] == 90.0 and ha["successes"] == "2/3" and base["successes"] == "3/3"
    assert ha["time_s_of_successes"] == 60.0 and ha["median_time_s"] == 60.0 and ha["attempts"] == 1.67
    assert "Hybrid_All 140.0 s against Base's 90.0 s; successes 2/3 against 3/3" in row["why"]
    assert "windows misread 20.0% against 10.0%" in row["why"], row["why"]


def test_a_count_below_one_is_refused_when_the_flags_are_parsed(capsys):
    from sleevelink.experiment import build_parser
    for flag in ("--jobs", "--trials"):
        with pytest.raises(SystemExit) as stop:
            build_parser().parse_args(["path", flag, "0"])
        assert stop.value.code == 2
        assert f"argument {flag}: 0: must be at least 1" in capsys.readouterr().err


def test_an_unknown_method_is_named(capsys):
    from sleevelink.experiment import main
    with pytest.raises(SystemExit) as stop:
        main(["fsm-frames", "--methods", "Hybrid_All,Joystick"])
    assert stop.value.code == 2
    assert "--methods: Joystick: not a method of fsm-frames (Hybrid_All, Hybrid_Discrete" in capsys.readouterr().err


def test_tasks_pick_a_subset_and_an_unknown_one_is_named(capsys):
    from sleevelink.experiment import EXPERIMENTS, main, report
    calls = EXPERIMENTS["fsm-frames"](2, "perfect", 0, ("Base",), (3, 4))
    assert [c.args for c in calls] == [("Base", s, "perfect", k) for k in (3, 4) for s in (0, 1)]
    assert report("fsm-frames", 2, "perfect", 0, [], ("Base",), (3, 4))["tasks"] == [3, 4]
    assert report("fsm-frames", 2, "perfect", 0, [])["tasks"] == [1, 2, 3, 4]
    with pytest.raises(SystemExit) as stop:
        main(["fsm-frames", "--tasks", "3,5"])
    assert stop.value.code == 2
    assert "--tasks: 5: not a task of fsm-frames (1, 2, 3, 4)" in capsys.readouterr().err
