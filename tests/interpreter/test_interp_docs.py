"""docs/interpreter.md's gesture tables say what the shipped biosleeve16 file does."""

import re
from pathlib import Path

import pytest

from interpreter.config import load_config

DOC = (Path(__file__).parents[2] / "docs" / "interpreter.md").read_text()


def table(title: str) -> list[list[str]]:
    """Rows of the first table after a line starting with ``title``."""
    rest = DOC[DOC.index(title):]
    rows = []
    for line in rest.splitlines()[1:]:
        if line.startswith("|"):
            rows.append([c.strip() for c in line.strip("|").split("|")])
        elif rows:
            break
    return rows[2:]  # without the header and the rule


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def test_cs_table(cfg):
    rows = table("CS (forearm pitch > 60°")
    assert {r[0]: r[2] for r in rows} == cfg.select
    for gesture, code, _name, _robot in rows:
        assert cfg.vocabulary.by_code(code) == gesture


def describe(rule) -> str:
    if rule.ctype == "VJ":
        return f"VJ {rule.command}"
    if rule.ctype == "MM" and rule.command == "gripper":
        return f"MM gripper {rule.args['closure']:g}"
    return f"{rule.ctype} {rule.command}"


def test_rover_table(cfg):
    rules = cfg.sets["rover1"].rules
    rows = table("Ground robots")
    assert len(rows) == len(rules)
    for (gesture, code, pitch, command), rule in zip(rows, rules):
        assert (gesture, cfg.vocabulary.by_code(code)) == (rule.gesture, rule.gesture)
        want = {"any": (None, None, None), "> -60": (-60.0, None, None), "<= -60": (None, -60.0, None)}
        bins = cfg.pitch_bins.names
        want.update({f"bin {name}": (None, None, bins.index(name)) for name in bins})
        assert want[pitch.split(" (")[0]] == (rule.pitch_above, rule.pitch_at_or_below, rule.pitch_bin)
        if rule.pitch_bin is not None:  # the bin's edges as the doc says them
            k, edges = rule.pitch_bin, cfg.pitch_bins.edges
            said = f"> {edges[k - 1]:g}" if k == len(edges) else f"<= {edges[k]:g}" if k == 0 else None
            assert pitch.endswith(f"({said})")
        assert command.startswith(describe(rule))
        if rule.ctype == "VJ":
            lo, hi = re.search(r"([\d.]+)-([\d.]+)", command).groups()
            assert (float(lo), float(hi)) == rule.speed


def test_arm_and_hand_tables(cfg):
    arm = cfg.sets["arm1"].rules
    rows = table("Arm (`arm1`)")
    assert [(r[0], r[2].split(" (")[0].replace(" while held", "")) for r in rows] == [
        (r.gesture, describe(r)) for r in arm]
    hand = cfg.sets["hand1"].rules
    rows = table("Hand (`hand1`)")
    assert [(r[0], r[2].split(" close")[0].split(" open")[0]) for r in rows] == [
        (r.gesture, "[" + ", ".join(f"{c:g}" for c in r.args["closure"]) + "]") for r in hand]


def test_fsm_table(cfg):
    roles = {role: g for g, role in cfg.sets["arm1_fsm"].fsm.roles.items()}
    for row in table("FSM (`arm1_fsm`"):
        names = [n.strip() for n in row[0].split("/")]
        gestures = [g.strip() for g in row[1].split("/")]
        assert [roles[n] for n in names] == gestures
