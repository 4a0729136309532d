"""A rendered deployment (deploy/render.py) started host by host inside a Network.

The harness renders the same files an operator would install, makes the
certificates with deploy/tls/make-certs.sh, starts the router on its host and
each agent on its own, and reads status the way a user does: zenoh-cli from
the operator station's namespace.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml
from netns import Network, Proc

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
AGENTS = str(Path(__file__).resolve().parent / "agents.py")
MAKE_CERTS = ROOT / "deploy" / "tls" / "make-certs.sh"


def _load_render():
    spec = importlib.util.spec_from_file_location("deploy_render", ROOT / "deploy" / "render.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


render = _load_render()


def agent_command(role: str) -> list[str]:
    return [sys.executable, AGENTS, role]


def sleevelink() -> list[str]:
    return [str(BIN / "sleevelink")]


def zenohd_path() -> str | None:
    return shutil.which("zenohd") or shutil.which("zenohd", path=str(Path.home() / ".cargo" / "bin"))


def wait_for(what: str, fn: Callable[[], Any], timeout: float, period: float = 0.1) -> Any:
    """Poll fn until it returns something truthy; fail naming what was awaited."""
    deadline = time.monotonic() + timeout
    last = None
    while time.monotonic() < deadline:
        last = fn()
        if last:
            return last
        time.sleep(period)
    raise AssertionError(f"timed out after {timeout:.1f}s waiting for {what} (last: {last!r})")


class Deployment:
    def __init__(self, net: Network, manifest: dict, workdir: Path):
        self.net = net
        self.workdir = workdir
        self.manifest_file = workdir / "hosts.yaml"
        self.manifest_file.write_text(yaml.safe_dump(manifest, sort_keys=False))
        self.m = render.load_manifest(self.manifest_file)
        self.out = workdir / "rendered"
        self.procs: dict[str, Proc] = {}
        self.last_cli: subprocess.CompletedProcess | None = None  # the last status get (statuses)
        for host, addr in self.m["hosts"].items():
            net.add_host(host, addr)
        if self.m.get("tls"):
            make_certs(Path(self.m["tls"]["dir"]), render.cert_names(self.m))
        render.render(self.m, self.out)

    # -- paths and commands -------------------------------------------------------
    def config(self, name: str) -> Path:
        host = self.m["router"]["host"] if name == "router" or name in self.m["operators"] else self.agent(name)["host"]
        return self.out / host / "zenoh" / f"{name}.json5"

    def agent(self, aid: str) -> dict:
        return next(a for a in self.m["agents"] if a["id"] == aid)

    def router_ids(self) -> set[str]:
        """The embedded router is an agent with a status; zenohd is not."""
        return {self.m["router"]["id"]} if self.m["router"]["kind"] == "embedded" else set()

    def router_argv(self) -> list[str]:
        argv = render.router_argv(self.m, str(self.config("router")))
        if argv[0] == "zenohd":
            return [zenohd_path() or "zenohd", *argv[1:]]
        return [*sleevelink(), *argv[1:]]

    def agent_argv(self, aid: str) -> list[str]:
        a = self.agent(aid)
        argv = render.agent_argv(self.m, a, str(self.config(aid)))
        return argv if a.get("command") else [*sleevelink(), *argv[1:]]

    # -- life cycle ---------------------------------------------------------------
    def start_router(self) -> Proc:
        r = self.m["router"]
        p = self.net.start(r["host"], "router", self.router_argv())
        self.procs["router"] = p
        wait_for("the router's port", lambda: self.port_open(r["host"], r["port"]) or not p.alive(), 20)
        assert p.alive(), f"router exited:\n{p.output()[-3000:]}"
        return p

    def port_open(self, host: str, port: int) -> bool:
        code = (f"import socket; s=socket.socket(); s.settimeout(0.5); "
                f"raise SystemExit(s.connect_ex(('{self.net.addr(host)}', {port})))")
        return self.net.run(host, [sys.executable, "-c", code], timeout=5).returncode == 0

    def start(self, aid: str) -> Proc:
        p = self.net.start(self.agent(aid)["host"], aid, self.agent_argv(aid))
        self.procs[aid] = p
        return p

    def start_all(self) -> None:
        self.start_router()
        for a in self.m["agents"]:
            self.start(a["id"])

    # -- reading status as a user does ---------------------------------------------
    def zenoh_cli(self, host: str, identity: str, *args: str, timeout: float = 20) -> subprocess.CompletedProcess:
        argv = [str(BIN / "zenoh"), "--config", str(self.config(identity)), *args]
        return self.net.run(host, argv, timeout=timeout)

    def statuses(self, host: str | None = None, identity: str | None = None) -> dict[str, dict]:
        """Every agent's status, via zenoh-cli get from the operator's host: id -> status."""
        host = host or self.m["router"]["host"]
        identity = identity or self.m["operators"][0]
        r = self.zenoh_cli(host, identity, "get", "-s", f"{self.m['namespace']}/**/status", "--decoder", "json")
        self.last_cli = r
        return parse_cli_statuses(r.stdout)

    def last_look(self) -> str:
        """The last zenoh-cli status get, in one line: its exit code, who answered, its stderr's end."""
        r = self.last_cli
        if r is None:
            return "no status get yet"
        return (f"zenoh-cli exit {r.returncode}, answered: {sorted(parse_cli_statuses(r.stdout))}, "
                f"stderr: {r.stderr.strip()[-300:]!r}")

    def status_of(self, aid: str) -> dict | None:
        return self.statuses().get(aid)


    def watch(self, robot: str, seconds: float) -> Proc:
        """Log the robot's state stream from the station (see agents.py watch)."""
        op = self.m["operators"][0]
        argv = [*agent_command("watch"), "--id", op, "--zenoh-config", str(self.config(op)),
                "--namespace", self.m["namespace"], "--robot", robot, "--seconds", str(seconds)]
        return self.net.start(self.m["router"]["host"], f"watch-{robot}-{len(self.net.procs)}", argv)


def watched(proc: Proc, events: bool = False) -> list[dict]:
    """The robot states a watch process printed (its events with ``events=True``)."""
    out = []
    for line in proc.output().splitlines():
        if line.startswith("{"):
            try:
                rec = json.loads(line)
            except ValueError:
                continue
            if ("event" in rec) == events:
                out.append(rec)
    return out


def is_moving(sample: dict) -> bool:
    return abs(sample["angular"]) > 0.1 or abs(sample["linear"]) > 0.05


def applied(status: dict | None) -> int:
    """Commands a robot applied, from its status (the rover keeps them under counters)."""
    if not status:
        return 0
    return int(status.get("counters", {}).get("applied", status.get("applied", 0)))


def parse_cli_statuses(text: str) -> dict[str, dict]:
    """zenoh-cli prints one JSON document per reply; pick out the status maps."""
    out = {}
    dec = json.JSONDecoder()
    i = 0
    while i < len(text):
        j = text.find("{", i)
        if j < 0:
            break
        try:
            obj, end = dec.raw_decode(text, j)
        except ValueError:
            i = j + 1
            continue
        i = end
        for doc in _status_maps(obj):
            out[doc["id"]] = doc
    return out


def _status_maps(obj) -> list[dict]:
    if isinstance(obj, dict):
        if "id" in obj and "kind" in obj and "uptime_s" in obj:
            return [obj]
        return [d for v in obj.values() for d in _status_maps(v)]
    if isinstance(obj, list):
        return [d for v in obj for d in _status_maps(v)]
    return []


def make_certs(tls_dir: Path, names: list[str]) -> None:
    r = subprocess.run(["bash", str(MAKE_CERTS), str(tls_dir), *names], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, f"make-certs.sh failed: {r.stderr}"
