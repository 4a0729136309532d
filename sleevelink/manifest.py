"""Deployment manifests: which agents to start, with which arguments and Zenoh settings.

A manifest is YAML::

    name: field-day
    namespace: sleevelink          # key prefix for every agent
    zenoh:                         # shared by every agent unless an agent overrides it
      mode: peer
      connect: [tcp/127.0.0.1:7447]
    agents:
      - service: robot             # a `sleevelink` subcommand
        id: rover1
        args: [rover, --world, field.yaml]   # extra arguments (before --id)
        listen: [tcp/127.0.0.1:7447]         # this agent's own Zenoh overrides
        restart: never             # never (default) | on-failure
        nice: 5                    # CPU priority (-20..19, default 0): on a shared host physics gives
                                   # way first (> 0), the control path goes first (< 0: needs
                                   # CAP_SYS_NICE, else the agent says so and runs at 0)
        host: robot-host-1         # for multi-host deployments; ignored by `up`
      - command: [python3, my_agent.py]  # any other program speaking the protocol:
        id: extra1                       # it gets the same --id/--namespace/zenoh flags

The fields are declared once, as the Structs below; errors read ``file:line: field: problem``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Union

import msgspec

from protocol.keys import check_id
from protocol.schema import Int, ListOf, Name, OneOf, Str
from protocol.yamlfile import Where, convert, read
from runtime.session import MODES, SessionError, check_endpoint

# The one list of services a manifest may start: each a `sleevelink` subcommand (sleevelink/cli.py)
# that runs one agent, with the agent kind it opens (runtime.service.open_agent(kind)), which names
# its status key <ns>/<kind>/<id>/status and its liveliness token <ns>/alive/<kind>/<id>.
# deploy/render.py gives each one's identity its liveliness key under access control, and
# deploy/acl/roles.yaml has one role per service (tests/multihost/test_render.py checks both).
SERVICE_KINDS = {"sleeve": "sleeve", "interpreter": "interpreter", "robot": "robot", "hand-tracking": "camera",
                 "skeleton": "skeleton", "record": "recorder", "router": "router", "replay": "replay", "viz": "viz"}
SERVICES = tuple(SERVICE_KINDS)
RESTART = ("never", "on-failure")
Scalar = Union[Str(4096), int, float, bool]
Endpoints = ListOf(Str(512), 64)


class ManifestError(ValueError):
    pass


class AgentSpec(msgspec.Struct, forbid_unknown_fields=True):
    """One agent of a manifest (the ``agents`` entries); ``service`` is "custom" for a command."""

    id: Name()
    service: OneOf(SERVICES) | None = None
    args: ListOf(Scalar, 256) = []
    mode: OneOf(MODES) | None = None
    connect: Endpoints | None = None
    listen: Endpoints | None = None
    restart: OneOf(RESTART) = "never"
    nice: Int(-20, 19) = 0
    host: Name() | None = None
    env: dict[str, Scalar] = {}
    command: ListOf(Str(4096), 256, 1) | None = None


class ZenohDoc(msgspec.Struct, forbid_unknown_fields=True):
    mode: OneOf(MODES) = "peer"
    connect: Endpoints = []
    listen: Endpoints = []


class ManifestDoc(msgspec.Struct):
    """The launcher's sections; others (deploy/render.py's hosts, router, ...) are left to their readers."""

    agents: ListOf(AgentSpec, 1024, 1)
    name: Name() | None = None
    namespace: Name() = "sleevelink"
    zenoh: ZenohDoc | None = None


@dataclass
class Manifest:
    path: Path
    name: str
    namespace: str
    mode: str
    connect: list[str]
    listen: list[str]
    agents: list[AgentSpec]
    raw: dict[str, Any]
    where: Where

    def command(self, agent: AgentSpec, executable: list[str]) -> list[str]:
        """The argv that starts one agent as its own process."""
        mode = agent.mode or self.mode
        listen = agent.listen if agent.listen is not None else self.listen
        connect = agent.connect if agent.connect is not None else self.connect
        connect = [ep for ep in connect if ep not in listen]  # never dial yourself
        head = agent.command if agent.command else [*executable, agent.service]
        argv = [*head, *agent.args, "--id", agent.id,
                "--namespace", self.namespace, "--mode", mode]
        for ep in connect:
            argv += ["--connect", ep]
        for ep in listen:
            argv += ["--listen", ep]
        return argv


def _endpoints(where: Where, path: list, eps: list[str] | None) -> None:
    for i, ep in enumerate(eps or []):
        try:
            check_endpoint(ep)
        except SessionError as e:
            raise where.error([*path, i], str(e)) from None


def load_manifest(path: str | Path) -> Manifest:
    path = Path(path)
    raw, where = read(path, "manifest", ManifestError)
    doc = convert(raw, ManifestDoc, where)
    for part in doc.namespace.split("/"):
        try:
            check_id(part, "namespace part")
        except ValueError as e:
            raise where.error(["namespace"], str(e)) from None
    zenoh = doc.zenoh or ZenohDoc()
    _endpoints(where, ["zenoh", "connect"], zenoh.connect)
    _endpoints(where, ["zenoh", "listen"], zenoh.listen)
    seen: set = set()
    for i, a in enumerate(doc.agents):
        _agent(where, i, a, seen)
    return Manifest(path, doc.name or path.stem, doc.namespace, zenoh.mode, zenoh.connect, zenoh.listen,
                    doc.agents, raw, where)


def _agent(where: Where, i: int, a: AgentSpec, seen: set) -> None:
    """Cross-field checks of agents[i]; fills service "custom" and argument strings."""
    if a.command is None and a.service is None:
        raise where.error(["agents", i, "service"], f"missing (one of {', '.join(SERVICES)}, or a command)")
    a.service = a.service or "custom"
    try:
        check_id(a.id, "id")
    except ValueError as e:
        raise where.error(["agents", i, "id"], str(e)) from None
    if (a.service, a.id) in seen:
        raise where.error(["agents", i], f"{a.service} {a.id} appears twice")
    seen.add((a.service, a.id))
    _endpoints(where, ["agents", i, "connect"], a.connect)
    _endpoints(where, ["agents", i, "listen"], a.listen)
    a.args = [str(x) for x in a.args]
    a.env = {k: str(v) for k, v in a.env.items()}
