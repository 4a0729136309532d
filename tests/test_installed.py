"""It works installed, not only from a checkout: `pip install .` (not editable) into a fresh
venv, then the shortened field day run from a directory that knows nothing of the checkout.

The new venv reads its dependencies from this environment's site-packages through one
``.pth`` line (the packages are the same; only sleevelink itself is built and installed),
so the test takes seconds to install instead of minutes. A ``.pth`` line adds a folder to
the path without running the ``.pth`` files inside it, so this environment's editable
install of the checkout does not leak in; the test checks where every package comes from.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig

import pytest

from sleevelink.demo_checks import CHECKS
from sleevelink.scenario import load_scenario
from tests.conftest import ROOT, unless_starved

# what a fresh clone does not have: a build from a copy without them cannot pick up stale files
NOT_SOURCE = (".git", ".venv", "out", "build", "*.egg-info", "__pycache__", ".pytest_cache", ".hypothesis")
PACKAGES = ("protocol", "runtime", "sleevelink", "deploy", "sleeve_edge", "interpreter", "robot_agents", "fleet",
            "hand_tracking", "skeleton_tracking", "sim_operator")


@pytest.mark.slow
def test_pip_install_then_field_day_short_from_an_unrelated_directory(tmp_path):
    venv, elsewhere, src = tmp_path / "venv", tmp_path / "elsewhere", tmp_path / "src"
    elsewhere.mkdir()
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(*NOT_SOURCE))
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    [site] = (venv / "lib").glob("python*/site-packages")
    (site / "zz_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    py, env = venv / "bin" / "python", {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    pip = subprocess.run([py, "-m", "pip", "install", "-q", "--no-deps", str(src)], cwd=elsewhere, env=env,
                         capture_output=True, text=True, timeout=600)
    assert pip.returncode == 0, pip.stderr[-3000:]

    code = f"import importlib, json; print(json.dumps([importlib.import_module(p).__file__ for p in {PACKAGES!r}]))"
    where = subprocess.run([py, "-c", code], cwd=elsewhere, env=env, capture_output=True, text=True, check=True)
    files = json.loads(where.stdout)
    assert all(f.startswith(str(site)) for f in files), files  # the installed copy, not the checkout

    out = tmp_path / "demo"
    done = subprocess.run([venv / "bin" / "sleevelink", "demo", "--scenario", "field-day-short", "--out", str(out),
                           "--json", str(out / "report.json")],
                          cwd=elsewhere, env=env, capture_output=True, text=True, timeout=600)
    log = (out / "agents.log").read_text() if (out / "agents.log").exists() else ""
    report = json.loads((out / "report.json").read_text())
    unless_starved(report)
    assert done.returncode == 0, f"{done.stdout[-2000:]}\n{done.stderr[-2000:]}\n{log[-3000:]}"
    steps = load_scenario(ROOT / "deploy" / "scenarios" / "field-day-short.yaml", set(CHECKS)).steps
    assert report["ok"] and len(report["steps"]) == len(steps) and all(s["ok"] for s in report["steps"]), \
        report["steps"]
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
