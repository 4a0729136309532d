"""Manifests for the multi-host tests: one agent per host, as in docs/deploy.md."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from deployment import agent_command, zenohd_path

# Both routers of docs/deploy.md: the embedded one always, zenohd where it is installed.
ROUTERS = [
    "embedded",
    pytest.param("zenohd", marks=pytest.mark.skipif(zenohd_path() is None, reason=(
        "zenohd is not installed (deploy/ci/install-multihost.sh builds it); the embedded router is tested"))),
]


def fleet_manifest(workdir: Path, robots: list[str], tls: bool = False, router_kind: str = "embedded",
                   namespace: str = "sleevelink", recorder: bool = False) -> dict:
    """router + station (operator, zenoh-cli) + interpreter + one host per rover.

    The rovers are the real robot agents; the interpreter holds a turn-on-the-spot
    drive for all of them (tests/multihost/agents.py driver)."""
    hosts = {"router": "10.77.0.1", "station": "10.77.0.2", "interp": "10.77.0.3"}
    hosts.update({f"h-{r}": f"10.77.0.{10 + i}" for i, r in enumerate(robots)})
    agents = [{"service": "interpreter", "id": "interp-1", "host": "interp",
               "command": agent_command("driver"), "args": ["--robots", ",".join(robots)]}]
    agents += [{"service": "robot", "id": r, "host": f"h-{r}", "args": ["rover"]} for r in robots]
    if recorder:  # the real MCAP recorder on a host of its own, 1 s chunks
        hosts["rec"] = "10.77.0.4"
        agents.append({"service": "record", "id": "recorder", "host": "rec",
                       "args": ["--out", str(workdir / "recording"), "--chunk-s", "1"]})
    m = {"namespace": namespace, "hosts": hosts, "router": {"host": "router", "kind": router_kind},
         "operators": ["station"], "agents": agents}
    if tls:
        m["tls"] = {"dir": str(workdir / "tls")}
    return m


# The operator of the short scenario: calibrate rest and wrist flexion, then hold a
# flexion with the forearm level, which the rover1 command set maps to VJ left
# (interpreter/command_sets/biosleeve16.yaml): the rover turns on the spot.
OPERATOR = {
    "vocabulary": "biosleeve16",
    "calibration": {"seconds_per_gesture": 2, "gestures": ["rest", "wrist_flexion"], "force": [0.4, 1.0]},
    "timeline": [
        {"gesture": "rest", "duration_s": 2.0, "force": 0.5, "forearm": [0, 0, 0], "upper_arm": [0, 0, 0]},
        {"gesture": "wrist_flexion", "duration_s": 600.0, "force": 0.8},
    ],
}


def chain_manifest(workdir: Path, tls: bool = False, router_kind: str = "embedded") -> dict:
    """The real chain, one agent per host: sleeve -> interpreter -> rover1, and the recorder."""
    script = workdir / "operator.yaml"
    script.write_text(yaml.safe_dump(OPERATOR, sort_keys=False))
    hosts = {"router": "10.77.0.1", "station": "10.77.0.2", "interp": "10.77.0.3", "rec": "10.77.0.4",
             "sleeve-host": "10.77.0.5", "h-rover1": "10.77.0.10"}
    agents = [
        {"service": "sleeve", "id": "s1", "host": "sleeve-host",
         "args": ["--source", "sim", "--script", str(script), "--model-dir", str(workdir / "models"),
                  "--pitch-edges", "-60"]},
        {"service": "interpreter", "id": "interp-1", "host": "interp", "args": ["--sleeve", "s1"]},
        {"service": "robot", "id": "rover1", "host": "h-rover1", "args": ["rover"]},
        {"service": "record", "id": "recorder", "host": "rec",
         "args": ["--out", str(workdir / "recording"), "--chunk-s", "1"]},
    ]
    m = {"namespace": "sleevelink", "hosts": hosts, "router": {"host": "router", "kind": router_kind},
         "operators": ["station"], "agents": agents}
    if tls:
        m["tls"] = {"dir": str(workdir / "tls")}
    return m
