"""A Zenoh session from CLI flags, a config file or the environment.

Default: peer mode, multicast scouting off, so one machine needs no router and
nothing leaves it. Errors (an endpoint that cannot be parsed, a port in use, an
unreadable config) become one ``SessionError`` line, never a traceback.
"""

from __future__ import annotations

import json
import os
import re
import socket
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

MODES = ("peer", "client", "router")
_ENDPOINT_RE = re.compile(r"^(tcp|udp|tls|quic|ws|unixsock-stream)/(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.\-]+):(\d{1,5})(\?.*|#.*)?$")
ENV_MODE = "SLEEVELINK_ZENOH_MODE"
ENV_CONNECT = "SLEEVELINK_CONNECT"
ENV_LISTEN = "SLEEVELINK_LISTEN"
ENV_CONFIG = "SLEEVELINK_ZENOH_CONFIG"
ENV_NAMESPACE = "SLEEVELINK_NAMESPACE"


class SessionError(RuntimeError):
    """A Zenoh session could not be configured or opened; the message is one line."""


def free_port() -> int:
    """A TCP port on loopback that nothing listens on now (for a test's or a bench's endpoint)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def loopback(port: int) -> str:
    """The Zenoh endpoint of a loopback port: ``tcp/127.0.0.1:PORT``."""
    return f"tcp/127.0.0.1:{port}"


def check_endpoint(ep: str) -> str:
    m = _ENDPOINT_RE.match(ep)
    if not m or not 0 < int(m.group(3)) < 65536:
        raise SessionError(
            f"endpoint {ep!r} cannot be parsed: expected PROTO/HOST:PORT, e.g. tcp/127.0.0.1:7447"
        )
    return ep


@dataclass
class ZenohSettings:
    mode: str = "peer"
    connect: list[str] = field(default_factory=list)
    listen: list[str] = field(default_factory=list)
    config_file: str | None = None
    multicast_scouting: bool = False
    # False when the mode is only the default: then a config file's own mode wins
    # (a deployment's client config must not silently become a peer that bypasses the router)
    mode_given: bool = True

    def validate(self) -> ZenohSettings:
        if self.mode not in MODES:
            raise SessionError(f"mode {self.mode!r} is not one of {', '.join(MODES)}")
        for ep in (*self.connect, *self.listen):
            check_endpoint(ep)
        if self.mode == "client" and not self.connect and not self.config_file:
            raise SessionError("client mode needs --connect ENDPOINT (a router or peer to join)")
        return self

    @classmethod
    def from_args(cls, args) -> ZenohSettings:
        """CLI flags win over the environment; both over the defaults."""
        env = os.environ
        connect = list(getattr(args, "connect", None) or _split(env.get(ENV_CONNECT)))
        listen = list(getattr(args, "listen", None) or _split(env.get(ENV_LISTEN)))
        mode = getattr(args, "mode", None) or env.get(ENV_MODE)
        return cls(
            mode=mode or "peer",
            mode_given=bool(mode),
            connect=connect,
            listen=listen,
            config_file=getattr(args, "zenoh_config", None) or env.get(ENV_CONFIG) or None,
        ).validate()

    def to_cli(self) -> list[str]:
        """Flags that reproduce these settings for a child process."""
        out = ["--mode", self.mode] if self.mode_given or not self.config_file else []
        for ep in self.connect:
            out += ["--connect", ep]
        for ep in self.listen:
            out += ["--listen", ep]
        if self.config_file:
            out += ["--zenoh-config", self.config_file]
        return out

    def build(self) -> zenoh.Config:
        if self.config_file:
            path = Path(self.config_file)
            try:
                text = path.read_text()
            except OSError as e:
                raise SessionError(f"zenoh config {path}: cannot read ({e.strerror})") from None
            try:
                conf = zenoh.Config.from_json5(text)
            except Exception as e:
                raise SessionError(f"zenoh config {path}: {_one_line(e)}") from None
        else:
            conf = zenoh.Config()
        try:
            if self.mode_given or not self.config_file:
                conf.insert_json5("mode", json.dumps(self.mode))
            else:
                self.mode = json.loads(conf.get_json("mode"))
            if self.connect:
                conf.insert_json5("connect/endpoints", json.dumps(self.connect))
            if self.listen:
                conf.insert_json5("listen/endpoints", json.dumps(self.listen))
            elif self.mode == "peer" and not self.config_file:
                # a peer with nothing to listen on still needs a local port for others to join
                conf.insert_json5("listen/endpoints", json.dumps(["tcp/127.0.0.1:0"]))
            if not self.config_file or not self.multicast_scouting:
                conf.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_scouting))
        except Exception as e:
            raise SessionError(f"zenoh config: {_one_line(e)}") from None
        return conf

    def open(self) -> zenoh.Session:
        conf = self.build()
        try:
            return zenoh.open(conf)
        except Exception as e:
            msg = _one_line(e)
            if "Address already in use" in msg or "os error 98" in msg:
                msg = f"cannot listen on {', '.join(self.listen)}: port in use"
            raise SessionError(f"zenoh session ({self.mode}): {msg}") from None


def _split(v: str | None) -> list[str]:
    return [x.strip() for x in v.split(",") if x.strip()] if v else []


def _one_line(e: BaseException) -> str:
    """The first line of a Zenoh error, without the Rust source location it carries."""
    text = str(e).strip().splitlines()
    line = text[0] if text else type(e).__name__
    return re.sub(r"\s+at /\S+\.rs:\d+\.?$", "", line)


def add_zenoh_args(p) -> None:
    g = p.add_argument_group("zenoh")
    g.add_argument("--mode", choices=MODES, help=f"zenoh mode (default peer, env {ENV_MODE})")
    g.add_argument("--connect", action="append", metavar="EP",
                   help=f"endpoint to connect to, repeatable (env {ENV_CONNECT}, comma-separated)")
    g.add_argument("--listen", action="append", metavar="EP",
                   help=f"endpoint to listen on, repeatable (env {ENV_LISTEN})")
    g.add_argument("--zenoh-config", metavar="FILE", help=f"zenoh JSON5 config file (env {ENV_CONFIG})")
    g.add_argument("--namespace", default=os.environ.get(ENV_NAMESPACE, "sleevelink"),
                   help="key prefix shared by one deployment (default sleevelink)")
