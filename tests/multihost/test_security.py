"""TLS on the router's links and access control by certificate identity."""

from __future__ import annotations

import json
import time

import pytest
from deployment import Deployment, agent_command, applied, make_certs, wait_for
from scenarios import ROUTERS, fleet_manifest

pytestmark = pytest.mark.multihost


def inject(d: Deployment, host: str, identity: str, config, *flags: str):
    argv = [*agent_command("inject"), "--id", identity, "--zenoh-config", str(config), *flags]
    return d.net.run(host, argv, timeout=30)


@pytest.mark.parametrize("router_kind", ROUTERS)
def test_only_the_interpreter_may_command_a_robot(net, tmp_path, router_kind):
    d = Deployment(net, fleet_manifest(tmp_path, ["rover-1"], tls=True, router_kind=router_kind), tmp_path)
    d.start_router()
    d.start("rover-1")
    wait_for("rover-1 in status", lambda: "rover-1" in d.statuses(), 30)
    # the station holds a valid certificate, but its identity may not put robot commands
    r = inject(d, "station", "station", d.config("station"), "--robot", "rover-1", "--count", "50")
    assert r.returncode == 0, r.stderr
    time.sleep(0.5)
    st = d.status_of("rover-1")
    assert st["counters"]["received"] == 0 and st["vj"] == [0.0, 0.0], st
    assert st["messages_in"].get("sleevelink/robot/rover-1/cmd", 0) == 0, st["messages_in"]
    # the interpreter's identity may, over the same router
    d.start("interp-1")
    wait_for("rover-1 driven by interp-1", lambda: applied(d.status_of("rover-1")) > 10, 20)
    # the station may engage the e-stop, which latches the robot
    r = inject(d, "station", "station", d.config("station"), "--estop", "--count", "3")
    assert r.returncode == 0, r.stderr
    wait_for("rover-1 e-stopped", lambda: (s := d.status_of("rover-1")) and s["estop"] and s["vj"] == [0.0, 0.0], 10)


@pytest.mark.parametrize("router_kind", ROUTERS)
def test_a_client_without_a_valid_certificate_cannot_join(net, tmp_path, router_kind):
    d = Deployment(net, fleet_manifest(tmp_path, ["rover-1"], tls=True, router_kind=router_kind), tmp_path)
    d.start_router()
    d.start("rover-1")
    wait_for("rover-1 in status", lambda: "rover-1" in d.statuses(), 30)
    # an impostor: the interpreter's name, signed by a CA of its own
    rogue_dir = tmp_path / "rogue-ca"
    make_certs(rogue_dir, ["interp-1"])
    conf = json.loads(d.config("interp-1").read_text())
    conf["transport"]["link"]["tls"].update({
        "root_ca_certificate": str(rogue_dir / "ca.pem"),
        "connect_certificate": str(rogue_dir / "interp-1.pem"),
        "connect_private_key": str(rogue_dir / "interp-1.key")})
    conf["connect"].update({"timeout_ms": 0, "exit_on_failure": True})
    rogue = tmp_path / "rogue.json5"
    rogue.write_text(json.dumps(conf))
    r = inject(d, "interp", "interp-1", rogue, "--robot", "rover-1", "--count", "5")
    assert r.returncode != 0 and "Unable to connect" in (r.stdout + r.stderr), r.stdout + r.stderr
    # no client certificate at all (the router requires mutual TLS)
    del conf["transport"]["link"]["tls"]["connect_certificate"], conf["transport"]["link"]["tls"]["connect_private_key"]
    conf["transport"]["link"]["tls"]["root_ca_certificate"] = str(tmp_path / "tls" / "ca.pem")
    rogue.write_text(json.dumps(conf))
    r = inject(d, "interp", "interp-1", rogue, "--robot", "rover-1", "--count", "5")
    assert r.returncode != 0 and "Unable to connect" in (r.stdout + r.stderr), r.stdout + r.stderr
    # plain TCP to the TLS port
    conf["connect"]["endpoints"] = [conf["connect"]["endpoints"][0].replace("tls/", "tcp/")]
    rogue.write_text(json.dumps(conf))
    r = inject(d, "interp", "interp-1", rogue, "--robot", "rover-1", "--count", "5")
    assert r.returncode != 0, r.stdout + r.stderr
    st = d.status_of("rover-1")
    assert st["counters"]["received"] == 0, st["counters"]
    assert set(d.statuses()) == {*d.router_ids(), "rover-1"}
