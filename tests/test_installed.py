"""It works installed, not only from a checkout: `pip install .` (not editable) into a fresh
venv, then the shortened field day run from a directory that knows nothing of the checkout
(conftest's ``installed`` and ``short_run``, which test_demo.py judges step by step too).
"""

from __future__ import annotations

import json

from tests.conftest import unless_starved

PACKAGES = ("protocol", "runtime", "sleevelink", "deploy", "sleeve_edge", "interpreter", "robot_agents", "fleet",
            "hand_tracking", "skeleton_tracking", "sim_operator")


def test_every_package_comes_from_the_installed_copy(installed):
    code = f"import importlib, json; print(json.dumps([importlib.import_module(p).__file__ for p in {PACKAGES!r}]))"
    where = installed.run(installed.venv / "bin" / "python", "-c", code, timeout=60)
    assert where.returncode == 0, where.stderr[-2000:]
    files = json.loads(where.stdout)
    assert all(f.startswith(str(installed.site)) for f in files), files  # the installed copy, not the checkout


def test_the_installed_field_day_runs_from_an_unrelated_directory(short_run):
    """The installed command exits cleanly and writes its recording where it was told, not into
    the checkout (each step's verdict is test_demo.py's)."""
    done, report, out = short_run
    log = (out / "agents.log").read_text() if (out / "agents.log").exists() else ""
    unless_starved(report)
    assert done.returncode == 0, f"{done.stdout[-2000:]}\n{done.stderr[-2000:]}\n{log[-3000:]}"
    assert report["mcap"] and all(p.startswith(str(out)) for p in report["mcap"])


def test_deployment_files_are_found_by_name_or_path(tmp_path):
    import deploy
    assert deploy.find("scenarios", "field-day-short") == deploy.folder("scenarios") / "field-day-short.yaml"
    assert deploy.find("manifests", "local.yaml").is_file()
    own = tmp_path / "mine.yaml"
    own.write_text("name: mine\n")
    assert deploy.find("scenarios", own) == own                          # a path is taken as given
    assert deploy.find("scenarios", "no-such") == deploy.Path("no-such")  # and so is an unknown name
    assert {"field-day", "field-day-short"} <= set(deploy.names("scenarios"))
    assert (deploy.folder("zenoh") / "router.json5").is_file()
