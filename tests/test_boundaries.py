"""No service package imports another; only protocol/ is shared (docs/ARCHITECTURE.md)."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SERVICES = ("sleeve_edge", "interpreter", "robot_agents", "fleet")


def imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("service", SERVICES)
def test_service_imports_no_other_service(service):
    offenders = []
    for path in (ROOT / service).rglob("*.py"):
        others = imported_packages(path) & (set(SERVICES) - {service})
        offenders += [f"{path.relative_to(ROOT)} imports {o}" for o in sorted(others)]
    assert not offenders, offenders


def test_protocol_imports_no_service_statically():
    offenders = [str(p.relative_to(ROOT)) for p in (ROOT / "protocol").rglob("*.py")
                 if imported_packages(p) & set(SERVICES)]
    assert not offenders, offenders


def test_architecture_doc_names_every_message_and_key():
    from protocol.messages import MESSAGE_TYPES
    doc = (ROOT / "docs" / "ARCHITECTURE.md").read_text()
    missing = [t for t in MESSAGE_TYPES if f"`{t}`" not in doc]
    assert not missing, f"docs/ARCHITECTURE.md does not describe {missing}"
