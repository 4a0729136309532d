"""deploy/render.py and deploy/zenoh/: the configs a deployment installs (no root needed)."""

from __future__ import annotations

import json
import re
import string

import pytest
import yaml
import zenoh
from deployment import ROOT, render

from sleevelink.manifest import load_manifest as load_launch_manifest

MANIFEST = ROOT / "deploy" / "hosts" / "three-hosts.yaml"


def test_three_host_manifest_renders_per_host_files(tmp_path):
    m = render.load_manifest(MANIFEST)
    written = {p.relative_to(tmp_path).as_posix() for p in render.render(m, tmp_path)}
    assert {"station/zenoh/router.json5", "station/zenoh/interp-1.json5", "robot-host/zenoh/rover1.json5",
            "sleeve-host/manifest.yaml", "robot-host/systemd/sleevelink-rover1.service"} <= written
    rover = json.loads((tmp_path / "robot-host/zenoh/rover1.json5").read_text())
    assert rover["mode"] == "client" and rover["connect"]["endpoints"] == ["tls/192.168.50.10:7447"]
    assert rover["transport"]["link"]["tls"]["connect_certificate"] == "/etc/sleevelink/tls/rover1.pem"
    unit = (tmp_path / "station/systemd/sleevelink-router.service").read_text()
    assert "ExecStart=/usr/local/bin/zenohd -c /etc/sleevelink/zenoh/router.json5" in unit
    host = yaml.safe_load((tmp_path / "robot-host/manifest.yaml").read_text())
    assert [a["id"] for a in host["agents"]] == ["rover1", "arm1", "hand1"]
    assert host["zenoh"] == {"mode": "client", "connect": ["tls/192.168.50.10:7447"]}
    # `sleevelink up` on that host reads it and starts each agent with its own config
    launch = load_launch_manifest(tmp_path / "robot-host/manifest.yaml")
    argv = launch.command(launch.agents[0], ["sleevelink"])
    assert argv[:3] == ["sleevelink", "robot", "rover"] and "--zenoh-config" in argv
    assert argv[argv.index("--zenoh-config") + 1] == "/etc/sleevelink/zenoh/rover1.json5"
    assert argv[argv.index("--mode") + 1] == "client"
    for p in written:
        if p.endswith(".json5"):
            zenoh.Config.from_json5((tmp_path / p).read_text())  # Zenoh itself accepts every config


def _puts(acl: dict, ident: str) -> list[str]:
    policy = next(p for p in acl["policies"] if p["subjects"] == [ident])
    rules = {r["id"]: r for r in acl["rules"]}
    return [k for rid in policy["rules"] for k in rules[rid]["key_exprs"]
            if rules[rid]["flows"] == ["ingress"] and "put" in rules[rid]["messages"]]


def test_access_control_gives_robot_commands_to_interpreters_only():
    acl = render.access_control(render.load_manifest(MANIFEST))
    assert acl["default_permission"] == "deny" and acl["enabled"]
    assert "sleevelink/robot/*/cmd" in _puts(acl, "interp-1")
    for ident in ("sleeve-1", "recorder", "rover1", "arm1", "station"):
        assert not any("/cmd" in k for k in _puts(acl, ident)), ident
    assert "sleevelink/estop" in _puts(acl, "station") and "sleevelink/estop" in _puts(acl, "interp-1")
    assert "sleevelink/estop" not in _puts(acl, "rover1")
    assert _puts(acl, "rover1") == ["sleevelink/robot/rover1/state", "sleevelink/robot/rover1/event",
                                    "sleevelink/robot/rover1/perception"]
    assert {"id": "rover1", "cert_common_names": ["rover1"]} in acl["subjects"]


def test_every_service_has_a_role():
    from sleevelink.manifest import SERVICE_KINDS

    assert set(render.load_roles()) == {*SERVICE_KINDS, "operator"}


def test_the_camera_trackers_command_robots_under_their_own_agent_kind(tmp_path):
    """hand-tracking (kind camera) and skeleton (kind skeleton) may put robot commands, as
    hand-tracking's role says, and each its own liveliness token; nothing else."""
    m = yaml.safe_load(MANIFEST.read_text())
    m["agents"] += [{"service": "hand-tracking", "id": "cam1", "host": "station", "args": ["--robot", "arm1"]},
                    {"service": "skeleton", "id": "skel1", "host": "station", "args": ["--robot", "arm1"]}]
    f = tmp_path / "trackers.yaml"
    f.write_text(yaml.safe_dump(m))
    m = render.load_manifest(f)
    acl = render.access_control(m)
    assert _puts(acl, "skel1") == _puts(acl, "cam1") == ["sleevelink/robot/*/cmd"]
    rules = {r["id"]: r for r in acl["rules"]}
    assert rules["alive-cam1"]["key_exprs"] == ["sleevelink/alive/camera/cam1"]
    assert rules["alive-skel1"]["key_exprs"] == ["sleevelink/alive/skeleton/skel1"]
    written = {p.relative_to(tmp_path / "out").as_posix() for p in render.render(m, tmp_path / "out")}
    assert "station/systemd/sleevelink-skel1.service" in written
    unit = (tmp_path / "out/station/systemd/sleevelink-skel1.service").read_text()
    assert "/opt/sleevelink/.venv/bin/sleevelink skeleton --robot arm1 --id skel1" in unit
    station = yaml.safe_load((tmp_path / "out/station/manifest.yaml").read_text())
    assert [a["service"] for a in station["agents"] if a["id"] in ("cam1", "skel1")] == ["hand-tracking", "skeleton"]


def test_leases_limit_which_robots_a_certificate_may_command():
    m = render.load_manifest(MANIFEST)
    m["leases"] = {"interp-1": ["rover1", "arm1"]}
    puts = _puts(render.access_control(m), "interp-1")
    assert "sleevelink/robot/rover1/cmd" in puts and "sleevelink/robot/arm1/cmd" in puts
    assert not any(k.endswith("/cmd") and "rover1" not in k and "arm1" not in k for k in puts), puts


@pytest.mark.parametrize("template,name,tls", [("client.json5", "rover1", False), ("client-tls.json5", "rover1", True),
                                               ("router.json5", "router", False)])
def test_templates_say_what_render_writes(template, name, tls):
    m = render.load_manifest(MANIFEST)
    if not tls:
        m = {**m, "tls": None}
    values = {"ROUTER_ADDR": "192.168.50.10", "ROUTER_PORT": "7447", "TLS_DIR": "/etc/sleevelink/tls", "NAME": name}
    text = string.Template((ROOT / "deploy" / "zenoh" / template).read_text()).substitute(values)
    got = json.loads(str(zenoh.Config.from_json5(text)))
    conf = render.router_config(m) if name == "router" else render.client_config(m, name)
    want = json.loads(str(zenoh.Config.from_json5(json.dumps(conf))))
    assert got == want


@pytest.mark.parametrize("edit,message", [
    (lambda m: m["agents"][0].update(host="nowhere"), "agents[0].host: 'nowhere' is not one of hosts"),
    (lambda m: m["router"].update(host="moon"), "router.host: must name one of hosts"),
    (lambda m: m["router"].update(kind="nginx"), "router.kind: 'nginx' is not one of embedded, zenohd"),
    (lambda m: m.update(tls="yes"), "tls: expected a mapping or nothing, got a string"),
    (lambda m: m["router"].update(port=99999), "router.port: 99999 out of range [1, 65535]"),
    (lambda m: m["agents"].append(dict(m["agents"][0])), "appears twice"),
])
def test_bad_manifests_name_the_field(tmp_path, edit, message):
    m = yaml.safe_load(MANIFEST.read_text())
    edit(m)
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(m))
    with pytest.raises(render.ManifestError, match=re.escape(message)):
        render.load_manifest(f)


def test_render_cli_reports_a_bad_manifest_in_one_line(tmp_path, capsys):
    f = tmp_path / "m.yaml"
    f.write_text("agents: [\n")
    assert render.main([str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("render: manifest") and "not valid YAML" in err and len(err.splitlines()) == 1
