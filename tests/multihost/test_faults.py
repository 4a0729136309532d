"""Faults across hosts: a dead interpreter, a pulled cable, a router restart."""

from __future__ import annotations

import re
import time

import pytest
from deployment import Deployment, applied, is_moving, sleevelink, wait_for, watched
from scenarios import ROUTERS, chain_manifest, fleet_manifest

pytestmark = pytest.mark.multihost
DEADMAN_MS = 300  # the rover's default (shared interface)


def first_stop_after(samples: list[dict], t_ns: int) -> float | None:
    """ms from t_ns until the robot reported itself still, or None."""
    for s in samples:
        if s["recv_ns"] > t_ns and not is_moving(s):
            return (s["recv_ns"] - t_ns) / 1e6
    return None


def moving_after(samples: list[dict], t_ns: int) -> bool:
    return any(s["recv_ns"] > t_ns and is_moving(s) for s in samples)


def started_rover(net, tmp_path, robots=("rover-1",), router_kind="embedded") -> Deployment:
    d = Deployment(net, fleet_manifest(tmp_path, list(robots), router_kind=router_kind), tmp_path)
    d.start_all()
    for r in robots:
        try:
            wait_for(f"{r} driven", lambda r=r: applied(d.status_of(r)) > 20, 30)
        except AssertionError as e:  # say whether the robot was silent or not driven
            raise AssertionError(f"{e}; the last look: {d.last_look()}") from None
    return d


def test_killed_interpreter_rover_stops_within_deadman_and_obeys_a_new_one(net, tmp_path, figures):
    """The real chain (sleeve -> interpreter -> rover1): the operator holds a wrist flexion
    (VJ left) throughout; kill -9 the interpreter, then start a new one."""
    d = Deployment(net, chain_manifest(tmp_path), tmp_path)
    d.start_all()
    wait_for("rover1 turning", lambda: applied(d.status_of("rover1")) > 20, 90, period=0.5)
    w = d.watch("rover1", seconds=14)
    wait_for("the watch sees the rover turning", lambda: any(is_moving(s) for s in watched(w)), 20)
    t_kill = time.time_ns()
    d.procs["interp-1"].kill9()
    time.sleep(1.5)
    t_restart = time.time_ns()
    d.start("interp-1")
    wait_for("the rover turning again", lambda: moving_after(watched(w), t_restart), 20)
    resumed_s = (next(s["recv_ns"] for s in watched(w) if s["recv_ns"] > t_restart and is_moving(s))
                 - t_restart) / 1e9
    stop_ms = first_stop_after(watched(w), t_kill)
    assert stop_ms is not None
    # on the rover's own clock, at any speed of the hosts: the first control step that found the
    # last command older than the deadman stopped it (the step before still found it fresh)
    dead = [e for e in watched(w, events=True) if e["event"] == "deadman" and t_kill < e["recv_ns"] < t_restart]
    assert len(dead) == 1, dead
    assert DEADMAN_MS < dead[0]["data"]["age_ms"] <= DEADMAN_MS + dead[0]["data"]["step_ms"], dead[0]
    assert not moving_after([s for s in watched(w) if s["recv_ns"] < t_restart], t_kill + int(stop_ms * 1e6))
    figures["interpreter_kill_stop_ms"] = round(stop_ms, 1)
    figures["interpreter_restart_resumed_s"] = round(resumed_s, 2)


@pytest.mark.parametrize("router_kind", ROUTERS)
def test_pulled_cable_stops_the_rover_and_it_rejoins_when_plugged_back(net, tmp_path, router_kind, figures):
    d = started_rover(net, tmp_path, router_kind=router_kind)
    pid = d.procs["rover-1"].pid
    w = d.watch("rover-1", seconds=1.0)
    wait_for("a state sample", lambda: watched(w), 20)
    d.net.link_down("h-rover-1")
    t_down = time.time_ns()
    # the rover's own deadman stops it: read its state on its own host... via status once back
    time.sleep(4.0)  # longer than the 3 s lease: the router forgets the rover
    # on a busy host one round of status queries can time out: poll until the interpreter answers
    def with_interpreter():
        st = d.statuses()
        return st if "interp-1" in st else None
    st = wait_for("interp-1 in status", with_interpreter, 20)
    assert "rover-1" not in st, sorted(st)
    d.net.link_up("h-rover-1")
    t_up = time.time_ns()
    back = wait_for("rover-1 back in status", lambda: d.status_of("rover-1"), 20)
    rejoin_s = (time.time_ns() - t_up) / 1e9
    assert back["pid"] == pid, "the rover was not restarted"
    assert back["counters"]["deadman_trips"] >= 1, back["counters"]
    before = applied(back)
    wait_for("rover-1 obeying again", lambda: applied(d.status_of("rover-1")) > before + 20, 10)
    figures[f"cable_rejoin_s[{router_kind}]"] = round(rejoin_s, 2)
    assert t_down < t_up


@pytest.mark.parametrize("router_kind", ROUTERS)
def test_router_restart_agents_reconnect_without_restarting(net, tmp_path, router_kind, figures):
    d = started_rover(net, tmp_path, robots=("rover-1", "rover-2"), router_kind=router_kind)
    pids = {a: d.procs[a].pid for a in ("interp-1", "rover-1", "rover-2")}
    d.procs["router"].kill9()
    time.sleep(1.0)
    t_restart = time.time_ns()
    d.start_router()
    want = {"interp-1", "rover-1", "rover-2"}
    st = wait_for("every agent back", lambda: (s := d.statuses()) and want <= set(s) and s, 30)
    reconnect_s = (time.time_ns() - t_restart) / 1e9
    assert {a: st[a]["pid"] for a in want} == pids
    for r in ("rover-1", "rover-2"):
        before = applied(d.status_of(r))
        wait_for(f"{r} obeying again", lambda r=r, b=before: applied(d.status_of(r)) > b + 20, 10)
    assert all(d.procs[a].alive() for a in want)
    figures[f"router_reconnect_s[{router_kind}]"] = round(reconnect_s, 2)


def test_killed_recorder_leaves_a_repairable_file_and_the_rest_runs_on(net, tmp_path, figures):
    d = Deployment(net, fleet_manifest(tmp_path, ["rover-1"], recorder=True), tmp_path)
    d.start_all()
    wait_for("rover-1 driven", lambda: applied(d.status_of("rover-1")) > 20, 30)
    st = wait_for("the recorder flushing chunks", lambda: (s := d.status_of("recorder")) and s["flushed"] > 100 and s, 20)
    d.procs["recorder"].kill9()
    flushed = st["flushed"]
    before = applied(d.status_of("rover-1"))
    wait_for("rover-1 obeying on", lambda: applied(d.status_of("rover-1")) > before + 40, 10)
    st = d.statuses()
    assert "recorder" not in st and {"interp-1", "rover-1"} <= set(st)
    lat = st["rover-1"]["latency_ms"]   # a figure, not a bar: the hosts share the machine's cores
    assert lat["n"] > 0 and lat["p50"] <= lat["p99"], lat
    figures["recorder_kill_rover_p99_ms"] = lat["p99"]
    [damaged] = sorted((tmp_path / "recording").glob("*.mcap"))
    fixed = tmp_path / "fixed.mcap"
    r = d.net.run("rec", [*sleevelink(), "record", "repair", str(damaged), "-o", str(fixed)], timeout=60)
    assert r.returncode == 0, r.stderr
    kept = int(re.search(r"(\d+) messages", r.stdout).group(1))
    # everything flushed before the kill survives (the status we read is at most a moment old)
    assert kept >= flushed, (kept, flushed, r.stdout)
    figures["recorder_kill_repaired_messages"] = kept
