"""Packages by role (docs/ARCHITECTURE.md): the contract, the runtime, five services, one composition root.

- ``protocol`` (the contract) imports no other package of ours;
- ``runtime`` imports only the contract;
- a service imports only the contract and the runtime, never another service nor
  the composition root;
- only ``sleevelink`` (the composition root) may know every service;
- ``deploy`` (the deployment files, installed as package data) is read by the
  composition root only, and knows no service.

Imports are checked statically (``import`` statements) and dynamically: any string
that names one of our modules (``importlib.import_module("fleet.viz")``,
``[python, "-m", "robot_agents.cli"]``) counts as an import of that package, and
importing every contract and runtime module in a fresh interpreter must load no
service module.
"""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONTRACT, RUNTIME, COMPOSITION, DEPLOY = "protocol", "runtime", "sleevelink", "deploy"
SERVICES = ("sleeve_edge", "interpreter", "robot_agents", "fleet", "hand_tracking", "skeleton_tracking",
            "sim_operator")
OURS = (CONTRACT, RUNTIME, COMPOSITION, DEPLOY, *SERVICES)
ALLOWED = {
    CONTRACT: {CONTRACT},
    RUNTIME: {CONTRACT, RUNTIME},
    **{s: {CONTRACT, RUNTIME, s} for s in SERVICES},
    COMPOSITION: set(OURS),
    DEPLOY: {CONTRACT, RUNTIME, COMPOSITION, DEPLOY},
}
MODULE_STRING = re.compile(rf"^({'|'.join(OURS)})(\.[a-z_][a-z0-9_]*)*$")


def is_module(dotted: str) -> bool:
    path = ROOT.joinpath(*dotted.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def imported_packages(path: Path) -> set[str]:
    """Our top-level packages a file names, by import statement or by a module-path string."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and MODULE_STRING.match(node.value):
            # a bare package name ("fleet") is a word as often as a module, and a logger may be
            # called "sleevelink.recorder": only a dotted path to a module that exists counts
            if "." in node.value and is_module(node.value):
                names.add(node.value.split(".")[0])
    return names & set(OURS)


@pytest.mark.parametrize("package", OURS)
def test_package_imports_only_what_its_role_allows(package):
    offenders = []
    for path in (ROOT / package).rglob("*.py"):
        for other in sorted(imported_packages(path) - ALLOWED[package]):
            offenders.append(f"{path.relative_to(ROOT)} names {other}")
    assert not offenders, offenders


def test_a_module_path_in_a_string_is_seen(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text('import importlib\nimportlib.import_module("fleet.viz")\nARGV = ["-m", "robot_agents.cli"]\n')
    assert imported_packages(probe) == {"fleet", "robot_agents"}


def test_contract_and_runtime_load_no_service_at_run_time():
    modules = [f"{pkg}.{p.stem}" for pkg in (CONTRACT, RUNTIME) for p in sorted((ROOT / pkg).glob("*.py"))
               if p.stem != "__init__"] + [f"{CONTRACT}.vocabulary"]
    code = ("import importlib, sys\n"
            f"for m in {modules!r}: importlib.import_module(m)\n"
            f"print(sorted({{n.split('.')[0] for n in sys.modules}} & {set(SERVICES) | {COMPOSITION}!r}))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_architecture_doc_names_every_message_and_key():
    from protocol.messages import MESSAGE_TYPES
    doc = (ROOT / "docs" / "ARCHITECTURE.md").read_text()
    missing = [t for t in MESSAGE_TYPES if f"`{t}`" not in doc]
    assert not missing, f"docs/ARCHITECTURE.md does not describe {missing}"
