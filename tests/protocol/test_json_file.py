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


def test_a_bad_json_path_is_one_line_when_the_flags_are_parsed(tmp_path):
    """Before a long run, not after it: a file where the folder should be, a folder as the file."""
    import argparse

    import pytest

    from runtime.json_file import json_out

    (tmp_path / "f").write_text("x")
    with pytest.raises(argparse.ArgumentTypeError, match="cannot make its folder"):
        json_out(str(tmp_path / "f" / "r.json"))
    with pytest.raises(argparse.ArgumentTypeError, match="is a folder, not a file"):
        json_out(str(tmp_path))
    assert json_out(str(tmp_path / "a" / "b" / "r.json")).parent.is_dir()


def test_a_command_refuses_a_bad_json_path_before_it_runs(tmp_path):
    import subprocess
    import sys

    from tests.conftest import ROOT

    (tmp_path / "f").write_text("x")
    done = subprocess.run([sys.executable, "-m", "sleevelink.cli", "bench", "codec", "--json",
                           str(tmp_path / "f" / "codec.json")], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "cannot make its folder" in done.stderr
    last = done.stderr.strip().splitlines()[-1]   # argparse: its usage, then the one error line
    assert "Traceback" not in done.stderr and last.startswith("sleevelink bench codec: error: argument --json")
