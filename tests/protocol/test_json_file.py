"""runtime.json_file: every --json PATH works where its folder does not exist yet."""

import json
from pathlib import Path

from runtime.json_file import write_json


def test_makes_the_folder_and_round_trips(tmp_path):
    path = tmp_path / "out" / "bench" / "edge.json"       # make bench on a fresh checkout
    assert write_json(path, {"ratio_to_peer": 3.28, "rows": [1, 2]}) == path
    assert json.loads(path.read_text()) == {"ratio_to_peer": 3.28, "rows": [1, 2]}
    assert path.read_text().endswith("}\n")


def test_default_turns_what_json_cannot_hold_into_text(tmp_path):
    path = write_json(str(tmp_path / "r.json"), {"mcap": Path("/x/rec.mcap")}, default=str, indent=1)
    assert json.loads(path.read_text()) == {"mcap": "/x/rec.mcap"}
