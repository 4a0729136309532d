"""World files: loaded into PyBullet DIRECT, errors naming the file and the field."""

from __future__ import annotations

import pytest

from robot_agents.world import World, WorldError, load_spec


def test_field_world_has_course_deck_gap_and_two_rover_starts():
    w = World.load("field.yaml")
    try:
        assert {"course_obstacle_1", "course_obstacle_2", "deck_west", "deck_east"} <= set(w.body)
        gap = w.spec.by_id("bridge_gap")
        assert gap.role == "gap" and "bridge_gap" not in w.body          # a region, not a body
        a, b = w.spec.start_for("rover1"), w.spec.start_for("rover2")
        assert a.position != b.position and a.position[2] == pytest.approx(0.16)
        # the gap is one rover deep: its floor is the ground, the decks stand 0.16 m
        lo, hi = w.p.getAABB(w.body["deck_west"])
        assert hi[2] == pytest.approx(0.16) and hi[0] == pytest.approx(gap.center[0] - gap.size[0] / 2)
    finally:
        w.close()


def _write(tmp_path, text):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    return f


@pytest.mark.parametrize("text,needle", [
    ("boxes:\n  - {id: a, center: [1, 2], size: [1, 1, 1]}\n", "bad.yaml:2: boxes[0].center: expected 3 items, got 2"),
    ("objects:\n  - {id: o, size: [1, 1, 1], position: [0, 0, 0], shape: cone}\n",
     "bad.yaml:2: objects[0].shape: 'cone' is not one of box, cylinder, sphere"),
    ("objects:\n  - {id: o, size: [1, 1, 1], position: [0, 0, 0], mass: -1}\n",
     "bad.yaml:2: objects[0].mass: -1 out of range [0.0001, 10000.0]"),
    ("platforms:\n  - {id: p, center: [0, 0, 0], size: [1, 1, 1], height: 2}\n",
     "bad.yaml:2: platforms[0].height: unknown field (expected one of center, size"),
    ("boxes:\n  - {id: a, center: [0, 0, 0], size: [1, 1, 1]}\n  - {id: a, center: [0, 0, 0], size: [1, 1, 1]}\n",
     "bad.yaml:3: boxes[1].id: 'a' is used more than once (first at boxes[0])"),
    ("start:\n  r1: {position: [0, 0, 0]}\n\n  r2: {position: [0, 0, 0], yaw_deg: north}\n",
     "bad.yaml:4: start.r2.yaw_deg: expected a number, got a string"),
    ("boxes: [\n", "bad.yaml:2: not valid YAML"),
])
def test_bad_world_files_name_the_file_and_field(tmp_path, text, needle):
    with pytest.raises(WorldError) as e:
        load_spec(_write(tmp_path, text))
    assert needle in str(e.value)


def test_unknown_world_name_lists_the_built_in_ones():
    with pytest.raises(WorldError) as e:
        load_spec("no_such_world")
    assert "field.yaml" in str(e.value)
