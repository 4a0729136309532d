"""Two agents started by `sleevelink up` over a real Zenoh session on loopback."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from protocol.messages import RobotCommand, encode
from runtime.session import ZenohSettings
from tests.conftest import ROOT, SLEEVELINK, endpoint, free_port, open_client, wait_for

ECHO = [sys.executable, str(ROOT / "tests" / "protocol" / "echo_agent.py")]
ZENOH_CLI = os.path.join(os.path.dirname(sys.executable), "zenoh")


def manifest(tmp_path, port, extra=""):
    path = tmp_path / "two.yaml"
    path.write_text(f"""
name: two-echo
zenoh:
  mode: peer
  connect: [{endpoint(port)}]
agents:
  - command: {json.dumps(ECHO)}
    id: e1
    listen: [{endpoint(port)}]
  - command: {json.dumps(ECHO)}
    id: e2
{extra}""")
    return path


def status_json(port, check=True):
    out = subprocess.run([*SLEEVELINK, "status", "--connect", endpoint(port), "--json", "--timeout", "1"],
                         cwd=ROOT, capture_output=True, text=True, timeout=30)
    if not check and out.returncode != 0:
        return []
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def ids(rows):
    return sorted(r["id"] for r in rows if r.get("kind") == "test")


@pytest.fixture
def deployment(procs, tmp_path):
    port = free_port()
    up = procs.sleevelink("up", str(manifest(tmp_path, port)))
    wait_for(lambda: ids(status_json(port, check=False)) == ["e1", "e2"], timeout=30, what="both agents in status")
    return up, port


def test_status_lists_both_agents_with_their_fields(deployment):
    _, port = deployment
    rows = status_json(port)
    for r in (r for r in rows if r["kind"] == "test"):
        for field in ("kind", "id", "version", "host", "pid", "uptime_s", "state", "messages_in",
                      "messages_out", "decode_errors", "last_error"):
            assert field in r, field
        assert r["state"] == "running" and r["mode"] == "echo"
    table = subprocess.run([*SLEEVELINK, "status", "--connect", endpoint(port)], cwd=ROOT,
                           capture_output=True, text=True, timeout=30).stdout
    assert "KIND" in table.splitlines()[0]
    assert any(line.split()[:3] == ["test", "e1", "running"] for line in table.splitlines())
    assert "others (2):" in table  # the fleet view under the table groups agents by kind
    view = json.loads(subprocess.run([*SLEEVELINK, "status", "--connect", endpoint(port), "--json", "--fleet"],
                                     cwd=ROOT, capture_output=True, text=True, timeout=30).stdout)
    assert sorted(r["id"] for r in view["others"]) == ["e1", "e2"] and view["stale"] == []


def test_zenoh_cli_reads_the_same_status(deployment):
    _, port = deployment
    out = subprocess.run([ZENOH_CLI, "--mode", "client", "--connect", endpoint(port), "get", "-s",
                          "sleevelink/**/status", "--decoder", "json"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    for aid in ("e1", "e2"):
        assert f'"id": "{aid}"' in out.stdout or f"'id': '{aid}'" in out.stdout, out.stdout


def test_garbage_is_counted_and_agent_stays_up(deployment):
    _, port = deployment
    settings = ZenohSettings(mode="client", connect=[endpoint(port)])
    with settings.open() as s:
        key = "sleevelink/robot/e1/cmd"
        time.sleep(0.5)
        s.put(key, b"\xc1not msgpack")
        s.put(key, b"\x81\xa1v\x07")
        s.put(key, encode(RobotCommand(seq=1, t_ns=1, ctype="VJ", name="drive",
                                       args={"linear": 0.1, "angular": 0.0})))
        def counted():
            e1 = next(r for r in status_json(port) if r["id"] == "e1")
            return e1 if e1["decode_errors"] == 2 and e1["commands_received"] == 1 else None
        e1 = wait_for(counted, timeout=15, what="decode errors counted")
        assert e1["state"] == "running"
        assert "not msgpack" in e1["last_error"] or "schema version" in e1["last_error"]


def test_sigterm_to_up_leaves_no_child(deployment):
    up, port = deployment
    pids = [r["pid"] for r in status_json(port) if r["kind"] == "test"]
    assert len(pids) == 2
    up.send_signal(signal.SIGTERM)
    out, _ = up.communicate(timeout=15)
    assert up.returncode == 0, out
    assert "all agents stopped" in out
    for pid in pids:
        assert not os.path.exists(f"/proc/{pid}") or "zombie" in open(f"/proc/{pid}/status").read().lower()


def test_crash_is_reported_with_exit_code(procs, tmp_path):
    port = free_port()
    path = manifest(tmp_path, port, extra="    args: [--crash-after, '1.0']\n")
    up = procs.sleevelink("up", str(path))
    time.sleep(4)
    up.send_signal(signal.SIGTERM)
    out, _ = up.communicate(timeout=15)
    assert "custom:e2 crashed with exit code 3" in out
    assert "restarting" not in out


def test_agent_sigterm_exits_zero(procs):
    port = free_port()
    p = procs.start([*ECHO, "--id", "solo", "--listen", endpoint(port)])
    with open_client(port) as s:
        wait_for(lambda: list(s.liveliness().get("sleevelink/alive/test/solo", timeout=0.5)),
                 timeout=15, what="liveliness token")
    p.send_signal(signal.SIGTERM)
    p.wait(timeout=30)  # a guard against a hang, not a speed bar (timers join within 1 s each)
    assert p.returncode == 0


def test_manifest_errors_name_the_field(procs, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("agents:\n  - service: toaster\n    id: t1\n")
    p = subprocess.run([*SLEEVELINK, "up", str(bad)], cwd=ROOT, capture_output=True, text=True, timeout=20)
    assert p.returncode == 2
    assert f"{bad}:2: agents[0].service: 'toaster' is not one of sleeve, interpreter" in p.stderr


def test_shipped_manifests_parse_and_start_every_service():
    for path in sorted((ROOT / "deploy" / "manifests").glob("*.yaml")):
        p = subprocess.run([*SLEEVELINK, "up", str(path), "--dry-run"], cwd=ROOT, capture_output=True,
                           text=True, timeout=20)
        assert p.returncode == 0, p.stderr
        lines = p.stdout.splitlines()
        assert lines and all("--id" in line and "--namespace" in line for line in lines)


def test_an_agent_that_cannot_start_stops_the_others(tmp_path):
    port = free_port()
    path = tmp_path / "broken.yaml"
    path.write_text(f"""
zenoh: {{mode: peer, connect: [{endpoint(port)}]}}
agents:
  - command: {json.dumps(ECHO)}
    id: e1
    listen: [{endpoint(port)}]
  - command: [/nonexistent/agent-binary]
    id: ghost
""")
    p = subprocess.run([*SLEEVELINK, "up", str(path)], cwd=ROOT, capture_output=True, text=True, timeout=30)
    assert p.returncode == 2
    assert "cannot start custom:ghost (/nonexistent/agent-binary" in p.stdout
    started = [line.split()[-1] for line in p.stdout.splitlines() if "started custom:e1 pid" in line]
    assert len(started) == 1
    status = f"/proc/{started[0]}/status"
    assert not os.path.exists(status) or "zombie" in open(status).read().lower()  # e1 was stopped


def test_nice_lowers_an_agents_cpu_priority_and_a_bad_value_is_named(tmp_path):
    port = free_port()
    says = [sys.executable, "-c", "import os; print('niceness', os.nice(0), flush=True)"]
    path = tmp_path / "nice.yaml"
    path.write_text(f"""
zenoh: {{mode: peer, connect: [{endpoint(port)}]}}
agents:
  - {{command: {json.dumps(says)}, id: low, nice: 7}}
  - {{command: {json.dumps(says)}, id: plain}}
""")
    p = subprocess.run([*SLEEVELINK, "up", str(path)], cwd=ROOT, capture_output=True, text=True, timeout=30)
    base = os.nice(0)
    assert f"[low] niceness {min(19, base + 7)}" in p.stdout, p.stdout
    assert f"[plain] niceness {base}" in p.stdout, p.stdout
    path.write_text(path.read_text().replace("nice: 7", "nice: 25"))
    p = subprocess.run([*SLEEVELINK, "up", str(path)], cwd=ROOT, capture_output=True, text=True, timeout=20)
    assert p.returncode == 2 and f"{path}:4: agents[0].nice: 25 out of range [-20, 19]" in p.stderr, p.stderr
    # a higher priority than the launcher's: granted with CAP_SYS_NICE, else said and run at the base
    path.write_text(path.read_text().replace("nice: 25", "nice: -3"))
    p = subprocess.run([*SLEEVELINK, "up", str(path)], cwd=ROOT, capture_output=True, text=True, timeout=30)
    granted = f"[low] niceness {max(-20, base - 3)}" in p.stdout
    refused = "[low] nice -3 not permitted (it needs CAP_SYS_NICE): running at nice" in p.stdout
    assert granted != refused, p.stdout
