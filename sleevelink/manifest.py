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
        host: robot-host-1         # for multi-host deployments; ignored by `up`
      - command: [python3, my_agent.py]  # any other program speaking the protocol:
        id: extra1                       # it gets the same --id/--namespace/zenoh flags

Errors name the file and the field.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from protocol.keys import check_id
from protocol.yamlfile import YamlFileError, read_yaml
from runtime.session import MODES, SessionError, check_endpoint

SERVICES = ("sleeve", "interpreter", "robot", "record", "router", "replay", "viz")
RESTART = ("never", "on-failure")


class ManifestError(ValueError):
    pass


@dataclass
class AgentSpec:
    service: str
    id: str
    args: list[str] = field(default_factory=list)
    mode: str | None = None
    connect: list[str] | None = None
    listen: list[str] | None = None
    restart: str = "never"
    host: str | None = None
    env: dict[str, str] = field(default_factory=dict)
    command: list[str] | None = None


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


def _where(path: Path, what: str) -> str:
    return f"manifest {path}: {what}"


def _endpoints(path: Path, where: str, v: Any) -> list[str]:
    if v is None:
        return []
    if not isinstance(v, list) or not all(isinstance(e, str) for e in v):
        raise ManifestError(_where(path, f"{where} must be a list of endpoints"))
    try:
        return [check_endpoint(e) for e in v]
    except SessionError as e:
        raise ManifestError(_where(path, f"{where}: {e}")) from None


def load_manifest(path: str | Path) -> Manifest:
    path = Path(path)
    try:
        doc = read_yaml(path, "manifest")
    except YamlFileError as e:
        raise ManifestError(str(e)) from None
    if not isinstance(doc, dict):
        raise ManifestError(_where(path, "expected a map with 'agents'"))
    z = doc.get("zenoh") or {}
    if not isinstance(z, dict):
        raise ManifestError(_where(path, "zenoh must be a map"))
    mode = z.get("mode", "peer")
    if mode not in MODES:
        raise ManifestError(_where(path, f"zenoh.mode {mode!r} is not one of {', '.join(MODES)}"))
    agents_doc = doc.get("agents")
    if not isinstance(agents_doc, list) or not agents_doc:
        raise ManifestError(_where(path, "agents must be a non-empty list"))
    agents, seen = [], set()
    for i, a in enumerate(agents_doc):
        agents.append(_agent(path, i, a, seen))
    namespace = doc.get("namespace", "sleevelink")
    try:
        for part in str(namespace).split("/"):
            check_id(part, "namespace")
    except ValueError as e:
        raise ManifestError(_where(path, str(e))) from None
    return Manifest(path, str(doc.get("name", path.stem)), str(namespace), mode,
                    _endpoints(path, "zenoh.connect", z.get("connect")),
                    _endpoints(path, "zenoh.listen", z.get("listen")), agents, doc)


def _agent(path: Path, i: int, a: Any, seen: set) -> AgentSpec:
    where = f"agents[{i}]"
    if not isinstance(a, dict):
        raise ManifestError(_where(path, f"{where} must be a map"))
    unknown = set(a) - {"service", "id", "args", "mode", "connect", "listen", "restart", "host", "env",
                        "command"}
    if unknown:
        raise ManifestError(_where(path, f"{where}: unknown field(s) {', '.join(sorted(unknown))}"))
    command = a.get("command")
    if command is not None and (not isinstance(command, list) or not command):
        raise ManifestError(_where(path, f"{where}.command must be a non-empty list"))
    service = a.get("service", "custom" if command else None)
    if command is None and service not in SERVICES:
        raise ManifestError(_where(path, f"{where}.service {service!r} is not one of {', '.join(SERVICES)}"))
    try:
        aid = check_id(str(a.get("id", "")), f"{where}.id")
    except ValueError as e:
        raise ManifestError(_where(path, str(e))) from None
    if (service, aid) in seen:
        raise ManifestError(_where(path, f"{where}: {service} {aid} appears twice"))
    seen.add((service, aid))
    args = a.get("args", [])
    if not isinstance(args, list):
        raise ManifestError(_where(path, f"{where}.args must be a list"))
    restart = a.get("restart", "never")
    if restart not in RESTART:
        raise ManifestError(_where(path, f"{where}.restart {restart!r} is not one of {', '.join(RESTART)}"))
    mode = a.get("mode")
    if mode is not None and mode not in MODES:
        raise ManifestError(_where(path, f"{where}.mode {mode!r} is not one of {', '.join(MODES)}"))
    env = a.get("env", {})
    if not isinstance(env, dict):
        raise ManifestError(_where(path, f"{where}.env must be a map"))
    return AgentSpec(
        service=service, id=aid, args=[str(x) for x in args], mode=mode,
        connect=_endpoints(path, f"{where}.connect", a["connect"]) if "connect" in a else None,
        listen=_endpoints(path, f"{where}.listen", a["listen"]) if "listen" in a else None,
        restart=restart, host=a.get("host"), env={str(k): str(v) for k, v in env.items()},
        command=[str(x) for x in command] if command else None,
    )
