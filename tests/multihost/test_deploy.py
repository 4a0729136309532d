"""Deployment across namespaces: one agent per host behind a router, status from another host."""

from __future__ import annotations

import json

import pytest
from deployment import Deployment, applied, sleevelink, wait_for
from scenarios import ROUTERS, chain_manifest, fleet_manifest

pytestmark = pytest.mark.multihost
ROBOTS = ["rover-1", "rover-2"]


@pytest.mark.parametrize("router_kind", ROUTERS)
def test_agents_on_separate_hosts_drive_and_answer_status_via_zenoh_cli(net, tmp_path, router_kind):
    d = Deployment(net, fleet_manifest(tmp_path, ROBOTS, router_kind=router_kind), tmp_path)
    d.start_all()
    want = {*d.router_ids(), "interp-1", *ROBOTS}
    st = wait_for("every agent's status via zenoh-cli", lambda: (s := d.statuses()) and want <= set(s) and s, 30)
    # each agent reports its own host (its namespace's hostname), so they really are apart
    assert st["rover-1"]["host"] == "h-rover-1" and st["interp-1"]["host"] == "interp"
    if router_kind == "embedded":
        assert st["router"]["kind"] == "router" and st["router"]["host"] == "router"
    # commands cross two links (interp -> router -> robot host) and turn both rovers
    wait_for("both rovers driven", lambda: all(applied(d.status_of(r)) > 20 for r in ROBOTS), 20)
    st = d.statuses()
    for r in ROBOTS:
        lat = st[r]["latency_ms"]
        assert lat["n"] > 20 and 0 < lat["p50"] <= lat["p99"], lat   # no bar on a shared host
        assert st[r]["counters"]["stale"] == 0 and st[r]["counters"]["out_of_order"] == 0, st[r]["counters"]
        assert abs(st[r]["vj"][1]) > 0.5, st[r]["vj"]


def test_sleevelink_status_from_the_station_lists_the_same_agents(net, tmp_path):
    d = Deployment(net, fleet_manifest(tmp_path, ["rover-1"]), tmp_path)
    d.start_all()
    wait_for("status via zenoh-cli", lambda: {"interp-1", "rover-1"} <= set(d.statuses()), 30)
    r = net.run("station", [*sleevelink(), "status", "--json", "--zenoh-config", str(d.config("station"))])
    assert r.returncode == 0, r.stderr
    listed = json.loads(r.stdout)
    ids = {a["id"] for a in (listed if isinstance(listed, list) else listed.get("agents", []))}
    assert {"router", "interp-1", "rover-1"} <= ids, listed



def test_short_scenario_sleeve_to_rover_across_hosts_over_tls(net, tmp_path, figures):
    """The real chain, each agent on its own host, over mutual TLS with access control:
    simulated EMG -> on-sleeve decision -> interpreter -> rover, all of it recorded."""
    d = Deployment(net, chain_manifest(tmp_path, tls=True), tmp_path)
    d.start_all()
    st = wait_for("rover1 turning on the operator's wrist flexion",
                  lambda: (s := d.statuses()) and applied(s.get("rover1")) > 20 and s, 90, period=0.5)
    rover, interp, sleeve = st["rover1"], st["interp-1"], st["s1"]
    assert rover["vj"][1] > 0.1 and abs(rover["vj"][0]) < 1e-6, rover["vj"]  # VJ left: turning on the spot
    assert rover["counters"]["stale"] == 0 and rover["counters"]["rejected"] == 0, rover["counters"]
    assert sleeve["host"] == "sleeve-host" and interp["host"] == "interp" and rover["host"] == "h-rover1"
    assert st["recorder"]["received"] > 0
    lat = rover["latency_ms"]
    figures["chain_decision_to_actuation_p99_ms"] = lat["p99"]   # a figure: no bar on a shared host
    assert 0 < lat["n"] <= rover["counters"]["applied"] and 0 < lat["p50"] <= lat["p99"], lat
