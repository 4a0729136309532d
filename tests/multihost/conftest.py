"""Fixtures for the multi-host tests: a fresh Network of namespaces per test, always torn down."""

from __future__ import annotations

import itertools
import json
import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from netns import Network, have_netns, sweep_stale  # noqa: E402

_counter = itertools.count()
_REASON = have_netns()


def pytest_collection_modifyitems(config, items):
    if _REASON is None:
        return
    skip = pytest.mark.skip(reason=f"multihost: {_REASON}")
    for item in items:
        if "multihost" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session", autouse=True)
def _no_stale_namespaces():
    if _REASON is None:
        sweep_stale()
    yield


FIGURES_FILE = Path(__file__).resolve().parents[2] / "out" / "multihost" / "figures.json"


@pytest.fixture(scope="session")
def figures():
    """Measured recovery figures, printed and written to out/multihost/figures.json."""
    found: dict[str, float] = {}
    yield found
    if found:  # merged into what earlier runs found (the slow load test runs on its own)
        FIGURES_FILE.parent.mkdir(parents=True, exist_ok=True)
        try:
            earlier = json.loads(FIGURES_FILE.read_text())
        except (OSError, ValueError):
            earlier = {}
        FIGURES_FILE.write_text(json.dumps({**earlier, **found}, indent=2, sort_keys=True) + "\n")
        print("\nmultihost figures:", json.dumps(found, sort_keys=True))


@pytest.fixture
def net(tmp_path: Path, request):
    tag = f"{os.getpid() % 10000}{next(_counter)}"
    with Network(tag=tag, logdir=tmp_path / "logs") as n:
        yield n
        if request.node.rep_call.failed if hasattr(request.node, "rep_call") else False:
            for p in n.procs:
                print(f"----- {p.name} on {p.host} -----\n{p.output()[-4000:]}")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, f"rep_{rep.when}", rep)
