"""Every YAML file kind names a wrong field as ``file:line: field: problem``.

Each case takes a shipped file, breaks one field on a known line and checks the
one-line error: the file, that line, the field's dotted path and the problem.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from interpreter.config import DEFAULT_FILE, load_config
from protocol.vocabulary import load_vocabulary
from robot_agents.arm_world import arm_world
from robot_agents.hand import HandCore
from robot_agents.world import WORLDS_DIR, World, load_spec
from sleeve_edge.sources.script import load as load_script
from sleevelink.demo import CHECKS
from sleevelink.manifest import load_manifest
from sleevelink.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def _render():
    spec = importlib.util.spec_from_file_location("deploy_render_yaml", ROOT / "deploy" / "render.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _arm(path):
    w = World.load(path)
    try:
        arm_world(w)
    finally:
        w.close()


def _hand(path):
    HandCore("h1", str(path)).world.close()


CASES = {
    # kind: (shipped file, old text, new text, loader, field, problem)
    "command sets": (DEFAULT_FILE, "  ttl_ms: 500", "  ttl_ms: fast", load_config,
                     "safety.ttl_ms", "expected an integer, got a string"),
    "command-set rule": (DEFAULT_FILE, "command: gripper, closure: 0.0}", "command: gripper, closure: 1.5}", load_config,
                         "sets.arm1.rules[2].closure", "1.5 out of range [0.0, 1.0]"),
    "world": (WORLDS_DIR / "table.yaml", "position: [0.5, -0.22, 0.02], mass: 0.1",
              "position: [0.5, -0.22, 0.02], mass: 0", load_spec, "objects[0].mass", "0 out of range [0.0001, 10000.0]"),
    "world, the arm's section": (WORLDS_DIR / "table.yaml", "  fov_deg: 60", "  fov_deg: 200", _arm,
                                 "camera.fov_deg", "200 out of range [5.0, 170.0]"),
    "world, the hand's section": (WORLDS_DIR / "hand.yaml", "  force_limit_n: 4.0", "  force_limt_n: 4.0", _hand,
                                  "hand.force_limt_n", "unknown field (expected one of base, force_limit_n)"),
    "manifest": (ROOT / "deploy/manifests/local.yaml", "{service: robot, id: arm1, args: [arm]}",
                 "{service: robot, id: arm1, args: [arm], restart: always}", load_manifest,
                 "agents[3].restart", "'always' is not one of never, on-failure"),
    "hosts manifest": (ROOT / "deploy/hosts/three-hosts.yaml", "  port: 7447", "  port: 74470",
                       lambda p: _render().load_manifest(p), "router.port", "74470 out of range [1, 65535]"),
    "scenario": (ROOT / "deploy/scenarios/field-day-short.yaml",
                 "{step: scan the table, gesture: supination, duration_s: 1.0}",
                 "{step: scan the table, gesture: supination, duration_s: 0}",
                 lambda p: load_scenario(p, set(CHECKS)), "operator.timeline[", "0 out of range (0.0, 86400.0]"),
    "operator script": (None, "", "timeline:\n  - {gesture: fist, duration_s: 1}\n  - {gesture: fist, duration_s: 1, "
                                  "upper_arm: [0, 0, 200]}\n", load_script, "timeline[1].upper_arm[2]",
                        "200 out of range [-180.0, 180.0]"),
    "vocabulary": (ROOT / "protocol/vocabulary/myo8.yaml", 'code: "3", name: radial_deviation',
                   'code: "3", nam: radial_deviation', load_vocabulary, "gestures[3].nam", "unknown field"),
}


def _broken(tmp_path, shipped, old, new) -> tuple[Path, int]:
    if shipped is None:
        text = new
        line = text.index("upper_arm")
    else:
        text = shipped.read_text()
        assert old in text, old
        text = text.replace(old, new, 1)
        line = text.index(new)
    path = tmp_path / (shipped.name if shipped is not None else "script.yaml")
    path.write_text(text)
    return path, text[:line].count("\n") + 1


@pytest.mark.parametrize("kind", list(CASES))
def test_a_wrong_field_names_file_line_and_field(tmp_path, kind):
    shipped, old, new, loader, field, problem = CASES[kind]
    if shipped is not None:
        loader(shipped)  # the shipped file itself loads
    path, line = _broken(tmp_path, shipped, old, new)
    with pytest.raises(ValueError) as e:
        loader(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}:{line}: {field}"), msg
    assert msg.endswith(problem) or problem in msg, msg
    assert len(msg.splitlines()) == 1


def test_roles_file_names_the_role(tmp_path):
    _render().load_roles(ROOT / "deploy/acl/roles.yaml")
    path = tmp_path / "roles.yaml"
    path.write_text("robot:\n  - '{ns}/robot/{id}/state'\nsleeve: {ns}\n")
    with pytest.raises(ValueError) as e:
        _render().load_roles(path)
    assert str(e.value).startswith(f"{path}:3: sleeve: expected a list or nothing, got a mapping")


def test_a_duplicate_key_is_refused_with_its_line(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("name: a\nagents:\n  - {service: robot, id: r1}\nname: b\n")
    with pytest.raises(ValueError, match=rf"manifest {path}:4: not valid YAML \(duplicate key 'name'\)"):
        load_manifest(path)
