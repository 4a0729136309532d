"""The fleet view of `sleevelink status`, as a pure function."""

from sleevelink.fleet_view import fleet_lines, fleet_view


def statuses():
    return [
        {"kind": "sleeve", "id": "s1", "state": "running", "model_id": "svm-1", "decision_rate_hz": 20.0},
        {"kind": "interpreter", "id": "i1", "state": "running", "sleeve": "s1", "selected_robot": "arm1",
         "command_set": "manipulation"},
        {"kind": "interpreter", "id": "i2", "state": "running", "sleeve": "s2", "selected_robot": "rover1"},
        {"kind": "robot", "id": "arm1", "state": "running", "robot_kind": "arm", "mode": "idle",
         "guard": "ok", "estop": False},
        {"kind": "robot", "id": "hand1", "state": "running", "robot_kind": "hand", "guard": "ok", "estop": True},
        {"kind": "recorder", "id": "rec", "state": "stopped: disk full: /x", "recording": False,
         "error": "disk full: /x", "flushed": 10, "drops": 3, "received_s": 90.0},
        {"kind": "replay", "id": "rp", "state": "replaying"},
    ]


def test_groups_selection_and_stale_reasons():
    alive = [("sleeve", "s1"), ("interpreter", "i1"), ("interpreter", "i2"), ("robot", "arm1"),
             ("robot", "hand1"), ("robot", "rover2"), ("recorder", "rec")]
    v = fleet_view(statuses(), alive, now_s=100.0)
    assert [r["id"] for r in v["interpreters"]] == ["i1", "i2"]
    assert v["interpreters"][0]["selected_robot"] == "arm1" and v["interpreters"][0]["stale"] == ""
    assert [r["id"] for r in v["robots"]] == ["arm1", "hand1", "rover2"]
    assert [r["id"] for r in v["others"]] == ["rp"]
    why = {(s["kind"], s["id"]): s["why"] for s in v["stale"]}
    assert why == {
        ("interpreter", "i2"): "selected robot rover1 is not alive; sleeve s2 is not alive",
        ("robot", "hand1"): "e-stop engaged",
        ("robot", "rover2"): "alive but not answering its status query",
        ("recorder", "rec"): "status is 10.0 s old; not recording: disk full: /x",
        ("replay", "rp"): "no liveliness token (gone?)",
    }
    text = "\n".join(fleet_lines(v))
    assert "interpreters (2):" in text and "selected_robot=arm1" in text
    assert "robot/rover2: alive but not answering" in text


def test_a_healthy_fleet_has_nothing_stale():
    v = fleet_view(statuses()[:2] + statuses()[3:4], [("sleeve", "s1"), ("interpreter", "i1"),
                                                     ("robot", "arm1")], now_s=0.0)
    assert v["stale"] == [] and len(v["sleeves"]) == 1 and v["recorders"] == []
