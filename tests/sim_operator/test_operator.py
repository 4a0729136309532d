"""The simulated operator: a pure core on message time, a seeded population, and corrections
it makes when it sees the world go wrong (a scripted disturbance), closed through the real
interpreter and robot cores (sleevelink/experiment.py)."""

from __future__ import annotations

import numpy as np
import pytest

from protocol.messages import Perception, RobotState
from sim_operator.core import LINK_M, Operator, Scheme, Task, arm_angles
from sim_operator.population import LEVELS, draw
from sleevelink.experiment import path_trial, pick_place_trial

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
