import subprocess

import pytest

from sleevelink.cli import SUBCOMMANDS
from tests.conftest import ROOT, SLEEVELINK


def run(*args):
    return subprocess.run([*SLEEVELINK, *args], cwd=ROOT, capture_output=True, text=True, timeout=60)


def test_help_lists_every_subcommand():
    out = run("--help")
    assert out.returncode == 0
    for name in SUBCOMMANDS:
        assert f"    {name}" in out.stdout, name


@pytest.mark.parametrize("argv", [[n, "--help"] for n in SUBCOMMANDS if n != "robot"]
                         + [["robot", k, "--help"] for k in ("rover", "arm", "hand")]
                         + [["bench", b, "--help"] for b in ("edge", "robots", "recorder", "fleet")])
def test_every_subcommand_has_help(argv):
    out = run(*argv)
    assert out.returncode == 0, out.stderr
    assert "usage:" in out.stdout


def test_unknown_subcommand_is_named():
    out = run("teleport")
    assert out.returncode == 2 and "unknown subcommand 'teleport'" in out.stderr


def test_every_manifest_service_is_a_subcommand_opening_its_agent_kind():
    """sleevelink/manifest.py's SERVICE_KINDS (services for `up`, render.py and the ACL roles) says
    which agent kind each service opens: its package calls open_agent with that kind."""
    from sleevelink.manifest import SERVICE_KINDS

    assert {"hand-tracking": "camera", "skeleton": "skeleton"}.items() <= SERVICE_KINDS.items()
    for service, kind in SERVICE_KINDS.items():
        assert service in SUBCOMMANDS, service
        package = ROOT / SUBCOMMANDS[service][0].split(".")[0]
        assert any(f'open_agent("{kind}", ' in p.read_text() for p in package.rglob("*.py")), (service, kind)
