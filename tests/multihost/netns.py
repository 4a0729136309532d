"""Separate hosts on one machine: Linux network namespaces on a private bridge.

A :class:`Network` makes one namespace per host plus a "switch" namespace that
holds a bridge; each host is joined to the bridge by a veth pair and gets an
address in 10.77.0.0/24. Nothing is added to the machine's own namespace:
the veth pairs are created inside the switch namespace, so deleting the
namespaces removes every link. Processes are started inside a host with
``ip netns exec``; :meth:`Network.close` kills every process left in each
namespace (``ip netns pids``) and deletes the namespaces, also after a failure.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

PREFIX = "slmh"
SUBNET = "10.77.0"


def have_netns() -> str | None:
    """None when namespaces can be made here, else the reason they cannot."""
    if os.geteuid() != 0:
        return "needs root (ip netns)"
    if shutil.which("ip") is None:
        return "needs iproute2 (apt-get install iproute2)"
    probe = f"{PREFIX}probe{os.getpid()}"
    r = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if r.returncode != 0:
        return f"ip netns add failed: {r.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return None


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    r = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10)
    if check and r.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {r.stderr.strip()}")
    return r


@dataclass
class Proc:
    host: str
    name: str
    popen: subprocess.Popen
    log: Path

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def output(self) -> str:
        try:
            return self.log.read_text(errors="replace")
        except OSError:
            return ""

    def kill9(self) -> None:
        if self.alive():
            os.kill(self.pid, signal.SIGKILL)
            self.popen.wait(timeout=5)

    def stop(self, timeout: float = 3.0) -> int | None:
        if self.alive():
            self.popen.send_signal(signal.SIGTERM)
            try:
                self.popen.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.kill9()
        return self.popen.returncode


@dataclass
class Network:
    """Hosts by name, each with its own address on one bridge."""

    tag: str
    logdir: Path
    hosts: dict[str, str] = field(default_factory=dict)  # name -> address
    ports: dict[str, str] = field(default_factory=dict)  # name -> switch-side veth
    procs: list[Proc] = field(default_factory=list)
    _made: list[str] = field(default_factory=list)

    @property
    def switch(self) -> str:
        return f"{PREFIX}{self.tag}sw"

    def ns(self, host: str) -> str:
        return f"{PREFIX}{self.tag}-{host}"

    def __enter__(self) -> Network:
        self.logdir.mkdir(parents=True, exist_ok=True)
        try:
            self._add_ns(self.switch)
            _ip("-n", self.switch, "link", "add", "br0", "type", "bridge")
            _ip("-n", self.switch, "link", "set", "br0", "up")
        except Exception:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _add_ns(self, name: str) -> None:
        _ip("netns", "add", name)
        self._made.append(name)
        _ip("-n", name, "link", "set", "lo", "up")

    def add_host(self, host: str, addr: str | None = None) -> str:
        """A new host on the bridge at addr (default 10.77.0.<n> for the n-th host)."""
        addr = addr or f"{SUBNET}.{len(self.hosts) + 1}"
        ns = self.ns(host)
        self._add_ns(ns)
        port = f"p{len(self.ports) + 1}"
        _ip("-n", self.switch, "link", "add", port, "type", "veth", "peer", "name", "eth0", "netns", ns)
        _ip("-n", self.switch, "link", "set", port, "master", "br0", "up")
        _ip("-n", ns, "addr", "add", f"{addr}/24", "dev", "eth0")
        _ip("-n", ns, "link", "set", "eth0", "up")
        self.hosts[host] = addr
        self.ports[host] = port
        return addr

    def addr(self, host: str) -> str:
        return self.hosts[host]

    # -- faults ---------------------------------------------------------------
    def link_down(self, host: str) -> None:
        """Pull the host's cable: its switch port goes down (the host sees no carrier)."""
        _ip("-n", self.switch, "link", "set", self.ports[host], "down")

    def link_up(self, host: str) -> None:
        _ip("-n", self.switch, "link", "set", self.ports[host], "up")

    # -- processes --------------------------------------------------------------
    def start(self, host: str, name: str, argv: list[str], env: dict[str, str] | None = None) -> Proc:
        log = self.logdir / f"{name}.log"
        fh = open(log, "ab")
        full_env = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
        popen = subprocess.Popen(self._in_host(host, argv), stdout=fh,
                                 stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                 env=full_env, start_new_session=True)
        fh.close()
        proc = Proc(host, name, popen, log)
        self.procs.append(proc)
        return proc

    def run(self, host: str, argv: list[str], timeout: float = 30.0) -> subprocess.CompletedProcess:
        return subprocess.run(self._in_host(host, argv), capture_output=True,
                              text=True, timeout=timeout, stdin=subprocess.DEVNULL)

    def _in_host(self, host: str, argv: list[str]) -> list[str]:
        """argv run in the host's namespace under its own hostname (a UTS namespace);
        every step execs, so the process id is the program's own."""
        return ["ip", "netns", "exec", self.ns(host), "unshare", "--uts", "--",
                "sh", "-c", 'hostname "$0" && exec "$@"', host, *argv]

    def close(self) -> None:
        for p in self.procs:
            try:
                p.stop(timeout=2.0)
            except Exception:
                pass
        for ns in reversed(self._made):
            kill_namespace(ns)
        self._made.clear()


def kill_namespace(ns: str) -> None:
    """Kill whatever still runs in a namespace of ours, then delete it."""
    r = _ip("netns", "pids", ns, check=False)
    for pid in r.stdout.split():
        try:
            os.kill(int(pid), signal.SIGKILL)
        except (ProcessLookupError, ValueError):
            pass
    deadline = time.monotonic() + 3
    while _ip("netns", "pids", ns, check=False).stdout.strip() and time.monotonic() < deadline:
        time.sleep(0.05)
    _ip("netns", "del", ns, check=False)


def sweep_stale() -> None:
    """Remove namespaces a killed earlier run of these tests left behind."""
    r = _ip("netns", "list", check=False)
    for line in r.stdout.splitlines():
        name = line.split()[0] if line.split() else ""
        if name.startswith(PREFIX):
            kill_namespace(name)
