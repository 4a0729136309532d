#!/usr/bin/env python3
"""Render a hosts manifest into per-host Zenoh configs, access control and systemd units.

    python deploy/render.py deploy/hosts/three-hosts.yaml --out build/deploy

The manifest (deploy/hosts/*.yaml) is a `sleevelink up` manifest
(sleevelink/manifest.py: agents with service, id, args, command) with a ``host``
on every agent, plus three sections of its own: ``hosts`` (name -> address),
``router`` (host, kind embedded|zenohd, port) and, optionally, ``tls`` (the
certificate directory on every host) and ``operators`` (identities of people
at the station, allowed the e-stop). For each host it writes:

    <host>/zenoh/<agent id>.json5   client config: the router's endpoint, TLS identity
    <host>/zenoh/router.json5       on the router's host: listen, TLS, access control
    <host>/manifest.yaml            that host's agents, for `sleevelink up` there
    <host>/systemd/*.service        one unit per agent (and the router)

With TLS, each agent's certificate common name is its id, and the router's
access control (deploy/acl/roles.yaml) lets each identity put only the keys of
its role: only interpreters and the camera trackers (hand-tracking, skeleton) put
on <ns>/robot/*/cmd, only interpreters and operators on <ns>/estop. Configs are JSON, which Zenoh reads as JSON5.
"""

import argparse
import copy
import json
import sys
from pathlib import Path
from typing import Annotated

import msgspec
import yaml
from msgspec import Meta

from protocol.keys import check_id
from protocol.schema import Int, ListOf, Name, OneOf
from protocol.yamlfile import Where, convert, load
from sleevelink.manifest import SERVICE_KINDS
from sleevelink.manifest import ManifestError as LaunchError
from sleevelink.manifest import load_manifest as load_launch

HERE = Path(__file__).resolve().parent
ROLES_FILE = HERE / "acl" / "roles.yaml"
UNIT_TEMPLATE = HERE / "systemd" / "sleevelink@.service.in"
ROUTER_KINDS = ("embedded", "zenohd")
# service -> the agent kind of its liveliness key <ns>/alive/<kind>/<id>: the launcher's one table
SERVICE_KIND = SERVICE_KINDS
# What every identity may do under the namespace besides its role's puts.
COMMON_INGRESS = ["declare_subscriber", "declare_queryable", "query", "reply",
                  "liveliness_query", "declare_liveliness_subscriber"]
ALL_MESSAGES = ["put", "delete", "declare_subscriber", "query", "reply", "declare_queryable",
                "liveliness_token", "liveliness_query", "declare_liveliness_subscriber"]
DEFAULT_PORT = 7447
LEASE_MS = 3000  # a dead link is noticed within 3 s (Zenoh's default is 10 s)
# Deeper transmit queues for data (Zenoh's default is 2 batches per priority): a
# subscriber that falls behind for a moment (the recorder, under load) is buffered for
# rather than dropped from on express (drop-on-congestion) streams; measured by
# `sleevelink bench fleet` and tests/multihost/test_load.py.
TX = {"lease": LEASE_MS, "keep_alive": 4,
      "queue": {"size": {"control": 2, "real_time": 4, "interactive_high": 4, "interactive_low": 4,
                         "data_high": 8, "data": 16, "data_low": 8, "background": 4}}}
# The router waits up to 20 ms (Zenoh's default: 1 ms) for room in a slow subscriber's
# queue before it drops a drop-on-congestion message: express messages are not
# batched, so 16 batches hold only 16 of them; a recorder starved of CPU for a
# moment then still gets everything.
ROUTER_DROP = {"drop": {"wait_before_drop": 20000, "max_wait_before_drop_fragments": 50000},
               "block": {"wait_before_close": 5000000}}


class ManifestError(ValueError):
    """A manifest problem; the message names the file, the line and the field."""


class RouterDoc(msgspec.Struct, forbid_unknown_fields=True):
    host: Name()
    kind: OneOf(ROUTER_KINDS) = "embedded"
    port: Int(1, 65535) = DEFAULT_PORT
    id: Name() = "router"


class TlsDoc(msgspec.Struct, forbid_unknown_fields=True):
    dir: Name(4096)  # the certificates of deploy/tls/make-certs.sh, on every host


# No `from __future__ import annotations` in this file: tests load it under another module
# name, and msgspec resolves string annotations through sys.modules.
class HostsDoc(msgspec.Struct):
    """The sections a hosts manifest adds to a launcher manifest (whose agents sleevelink.manifest checks)."""

    hosts: Annotated[dict[Name(), Name()], Meta(min_length=1)]  # host name -> address
    router: RouterDoc
    operators: ListOf(Name(), 256) = []
    # interpreter id -> the robots its certificate may lease (command); unlisted: every robot
    leases: dict[Name(), ListOf(Name(), 256)] = {}
    tls: TlsDoc | None = None
    namespace: Name() = "sleevelink"
    config_dir: Name(4096) = "/etc/sleevelink/zenoh"
    install_dir: Name(4096) = "/opt/sleevelink"  # the checkout whose .venv holds sleevelink
    name: Name() = "sleevelink"


def load_manifest(path: str | Path) -> dict:
    """The launcher checks the agent list (sleevelink.manifest); this adds the host sections."""
    try:
        launch = load_launch(path)
    except LaunchError as e:
        raise ManifestError(str(e)) from None
    where = Where(launch.where.file, launch.where.lines, ManifestError)
    doc = convert(launch.raw, HostsDoc, where)
    for path_, name in [*((["hosts", h], h) for h in doc.hosts), (["router", "id"], doc.router.id),
                        *((["operators", i], op) for i, op in enumerate(doc.operators))]:
        try:
            check_id(name, "name")
        except ValueError as e:
            raise where.error(path_, str(e)) from None
    if doc.router.host not in doc.hosts:
        raise where.error(["router", "host"], f"must name one of hosts ({', '.join(doc.hosts)})")
    seen: set[str] = set()
    for i, a in enumerate(launch.agents):  # each a service of SERVICE_KIND, or "custom" with a command
        if a.id in seen:
            raise where.error(["agents", i, "id"], f"{a.id!r} appears twice")
        seen.add(a.id)
        if a.host not in doc.hosts:
            raise where.error(["agents", i, "host"], f"{a.host!r} is not one of hosts ({', '.join(doc.hosts)})")
    m = msgspec.to_builtins(doc)
    m["agents"] = [_agent(a) for a in launch.agents]
    return m


def _agent(a) -> dict:
    """An agent of the launcher's manifest as the plain map the functions below read."""
    d = {"service": a.service, "id": a.id, "host": a.host, "args": list(a.args)}
    d.update({k: getattr(a, k) for k in ("command", "env", "nice") if getattr(a, k)})
    if a.restart != "never":
        d["restart"] = a.restart
    return d


# -- Zenoh configs ---------------------------------------------------------------
def proto(m: dict) -> str:
    return "tls" if m.get("tls") else "tcp"


def router_endpoint(m: dict) -> str:
    r = m["router"]
    return f"{proto(m)}/{m['hosts'][r['host']]}:{r['port']}"


def router_listen(m: dict) -> list[str]:
    return [f"{proto(m)}/0.0.0.0:{m['router']['port']}"]


def _tls_block(m: dict, name: str, listening: bool) -> dict:
    d = m["tls"]["dir"]
    # enable_mtls on both sides: the router asks for, and the client presents, a certificate
    block = {"root_ca_certificate": f"{d}/ca.pem", "enable_mtls": True,
             "connect_certificate": f"{d}/{name}.pem", "connect_private_key": f"{d}/{name}.key"}
    if listening:
        block.update({"listen_certificate": f"{d}/{name}.pem", "listen_private_key": f"{d}/{name}.key"})
    return block


def router_config(m: dict) -> dict:
    conf = {
        "mode": "router",
        "listen": {"endpoints": router_listen(m)},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"link": {"tx": copy.deepcopy(TX)}},
    }
    conf["transport"]["link"]["tx"]["queue"]["congestion_control"] = copy.deepcopy(ROUTER_DROP)
    if m.get("tls"):
        conf["transport"]["link"]["tls"] = _tls_block(m, m["router"]["id"], listening=True)
        conf["access_control"] = access_control(m)
    return conf


def client_config(m: dict, name: str) -> dict:
    conf = {
        "mode": "client",
        # keep trying: an agent started before the router, or cut off from it, rejoins by itself
        "connect": {"endpoints": [router_endpoint(m)], "timeout_ms": -1, "exit_on_failure": False,
                    "retry": {"period_init_ms": 250, "period_max_ms": 1000, "period_increase_factor": 2}},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"link": {"tx": copy.deepcopy(TX)}},
    }
    if m.get("tls"):
        conf["transport"]["link"]["tls"] = _tls_block(m, name, listening=False)
    return conf


def load_roles(path: Path = ROLES_FILE) -> dict[str, list[str]]:
    """Role -> the key expressions it may put ({ns} and {id} filled in per identity)."""
    roles, _where, _doc = load(path, dict[Name(), ListOf(Name(1024), 256) | None], "roles", ManifestError)
    return {k: list(v or []) for k, v in roles.items()}


def access_control(m: dict, roles: dict[str, list[str]] | None = None) -> dict:
    """One subject per identity (its certificate's common name), one put rule per identity."""
    roles = roles or load_roles()
    ns = m["namespace"]
    rules = [
        {"id": "common", "permission": "allow", "flows": ["ingress"], "messages": COMMON_INGRESS,
         "key_exprs": [f"{ns}/**"]},
        {"id": "deliver", "permission": "allow", "flows": ["egress"], "messages": ALL_MESSAGES,
         "key_exprs": [f"{ns}/**"]},
    ]
    subjects, policies = [], []
    identities = [(a["id"], a["service"]) for a in m["agents"]] + [(op, "operator") for op in m["operators"]]
    for ident, role in identities:
        if role == "custom":
            raise ManifestError(f"agent {ident}: a custom command needs a service (its role) under tls")
        if role not in roles:
            raise ManifestError(f"{ROLES_FILE}: no role {role!r} (needed by {ident})")
        # {lease}: one key per robot this identity may lease (robot_agents/lease.py), or any robot
        leases = m.get("leases", {}).get(ident, ["*"])
        keys = [k.format(ns=ns, id=ident, lease=r) for k in roles[role]
                for r in (leases if "{lease}" in k else [None])]
        own = ["common", "deliver"]
        if role in SERVICE_KIND:
            rules.append({"id": f"alive-{ident}", "permission": "allow", "flows": ["ingress"],
                          "messages": ["liveliness_token"],
                          "key_exprs": [f"{ns}/alive/{SERVICE_KIND[role]}/{ident}"]})
            own.append(f"alive-{ident}")
        if keys:
            rules.append({"id": f"put-{ident}", "permission": "allow", "flows": ["ingress"],
                          "messages": ["put"], "key_exprs": keys})
            own.append(f"put-{ident}")
        subjects.append({"id": ident, "cert_common_names": [ident]})
        policies.append({"id": f"policy-{ident}", "rules": own, "subjects": [ident]})
    return {"enabled": True, "default_permission": "deny", "rules": rules,
            "subjects": subjects, "policies": policies}


# -- launcher manifests and units --------------------------------------------------
def agent_argv(m: dict, a: dict, config_path: str) -> list[str]:
    base = list(a.get("command") or ["sleevelink", a["service"]])
    return [*base, *a["args"], "--id", a["id"], "--zenoh-config", config_path,
            "--namespace", m["namespace"]]


def router_argv(m: dict, config_path: str) -> list[str]:
    if m["router"]["kind"] == "zenohd":
        return ["zenohd", "-c", config_path]
    return ["sleevelink", "router", "--id", m["router"]["id"], "--zenoh-config", config_path,
            "--namespace", m["namespace"], *sum((["--listen", ep] for ep in router_listen(m)), [])]


def host_manifest(m: dict, host: str) -> dict:
    """The agents of one host in the launcher's manifest format (sleevelink/manifest.py)."""
    cdir = m["config_dir"]
    agents = []
    for a in m["agents"]:
        if a["host"] == host:
            entry = {"service": a["service"], "id": a["id"], "host": host,
                     "args": [*a["args"], "--zenoh-config", f"{cdir}/{a['id']}.json5"]}
            for k in ("command", "restart", "env", "nice"):
                if a.get(k):
                    entry[k] = a[k]
            if entry["service"] == "custom":
                del entry["service"]
            agents.append(entry)
    return {"name": f"{m['name']}-{host}", "namespace": m["namespace"],
            "zenoh": {"mode": "client", "connect": [router_endpoint(m)]}, "agents": agents}


def systemd_unit(m: dict, description: str, argv: list[str]) -> str:
    """systemd wants an absolute ExecStart: the virtualenv's sleevelink, cargo's zenohd."""
    exe = {"sleevelink": f"{m['install_dir']}/.venv/bin/sleevelink", "zenohd": "/usr/local/bin/zenohd"}
    argv = [exe.get(argv[0], argv[0]), *argv[1:]]
    return (UNIT_TEMPLATE.read_text().replace("@DESCRIPTION@", description)
            .replace("@EXEC@", " ".join(argv)).replace("@INSTALL_DIR@", m["install_dir"]))


def render(m: dict, out: Path) -> list[Path]:
    """Write every host's files under out/<host>/; returns the paths written."""
    written = []

    def put(rel: str, text: str) -> None:
        p = out / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
        written.append(p)

    cdir = m["config_dir"]
    r = m["router"]
    put(f"{r['host']}/zenoh/router.json5", _json(router_config(m)))
    put(f"{r['host']}/systemd/sleevelink-router.service",
        systemd_unit(m, f"sleevelink Zenoh router ({r['kind']})", router_argv(m, f"{cdir}/router.json5")))
    for a in m["agents"]:
        put(f"{a['host']}/zenoh/{a['id']}.json5", _json(client_config(m, a["id"])))
        put(f"{a['host']}/systemd/sleevelink-{a['id']}.service",
            systemd_unit(m, f"sleevelink {a['service']} {a['id']}", agent_argv(m, a, f"{cdir}/{a['id']}.json5")))
    for op in m["operators"]:
        host = r["host"]
        put(f"{host}/zenoh/{op}.json5", _json(client_config(m, op)))
    for host in m["hosts"]:
        hm = host_manifest(m, host)
        if hm["agents"]:
            put(f"{host}/manifest.yaml", yaml.safe_dump(hm, sort_keys=False))
    return written


def cert_names(m: dict) -> list[str]:
    """make-certs.sh arguments: the router with its address as SAN, then every identity."""
    r = m["router"]
    return [f"{r['id']}={m['hosts'][r['host']]}", *[a["id"] for a in m["agents"]], *m["operators"]]


def _json(d: dict) -> str:
    return json.dumps(d, indent=2) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="deploy/render.py", description=__doc__.split("\n\n")[0])
    p.add_argument("manifest")
    p.add_argument("--out", default="build/deploy", help="output directory (default build/deploy)")
    args = p.parse_args(argv)
    try:
        m = load_manifest(args.manifest)
        written = render(m, Path(args.out))
    except ManifestError as e:
        print(f"render: {e}", file=sys.stderr)
        return 2
    for path in written:
        print(path)
    if m.get("tls"):
        print(f"certificates: deploy/tls/make-certs.sh {m['tls']['dir']} {' '.join(cert_names(m))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
