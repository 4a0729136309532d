import argparse
import socket

import pytest

from protocol.keys import Keys
from runtime.session import SessionError, ZenohSettings, add_zenoh_args
from tests.conftest import endpoint


def parse(*argv):
    p = argparse.ArgumentParser()
    add_zenoh_args(p)
    return p.parse_args(list(argv))


def test_defaults_are_peer_without_multicast(monkeypatch):
    for var in ("SLEEVELINK_ZENOH_MODE", "SLEEVELINK_CONNECT", "SLEEVELINK_LISTEN", "SLEEVELINK_ZENOH_CONFIG"):
        monkeypatch.delenv(var, raising=False)
    s = ZenohSettings.from_args(parse())
    assert (s.mode, s.connect, s.listen, s.multicast_scouting) == ("peer", [], [], False)


def test_environment_and_flags(monkeypatch):
    monkeypatch.setenv("SLEEVELINK_CONNECT", "tcp/127.0.0.1:7000,tcp/127.0.0.1:7001")
    monkeypatch.setenv("SLEEVELINK_ZENOH_MODE", "client")
    s = ZenohSettings.from_args(parse())
    assert s.mode == "client" and s.connect == ["tcp/127.0.0.1:7000", "tcp/127.0.0.1:7001"]
    s = ZenohSettings.from_args(parse("--connect", "tcp/127.0.0.1:9", "--mode", "peer"))
    assert s.mode == "peer" and s.connect == ["tcp/127.0.0.1:9"]


@pytest.mark.parametrize("ep", ["127.0.0.1:7447", "tcp/127.0.0.1", "tcp/127.0.0.1:99999", "bogus/x:1"])
def test_unparseable_endpoint_is_one_clear_error(ep):
    with pytest.raises(SessionError, match="cannot be parsed"):
        ZenohSettings(connect=[ep]).validate()


def test_client_needs_somewhere_to_connect():
    with pytest.raises(SessionError, match="client mode needs --connect"):
        ZenohSettings(mode="client").validate()


def test_unreadable_config(tmp_path):
    with pytest.raises(SessionError, match="cannot read"):
        ZenohSettings(config_file=str(tmp_path / "missing.json5")).open()
    bad = tmp_path / "bad.json5"
    bad.write_text("{ mode: ")
    with pytest.raises(SessionError, match="bad.json5"):
        ZenohSettings(config_file=str(bad)).open()


def test_port_in_use():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(SessionError, match="port in use"):
            ZenohSettings(listen=[endpoint(port)]).open()


def test_cli_reports_bad_endpoint_in_one_line(procs):
    p = procs.sleevelink("router", "--listen", "nonsense")
    out, _ = p.communicate(timeout=20)
    assert p.returncode == 2
    assert out.strip().splitlines() == ["sleevelink router: endpoint 'nonsense' cannot be parsed: "
                                        "expected PROTO/HOST:PORT, e.g. tcp/127.0.0.1:7447"]


def test_keys_namespace_and_ids():
    k = Keys("lab2")
    assert k.sleeve_gesture("s1") == "lab2/sleeve/s1/gesture"
    assert k.robot_cmd("rover1") == "lab2/robot/rover1/cmd"
    assert k.status("robot", "arm1") == "lab2/robot/arm1/status"
    assert k.alive("sleeve", "s1") == "lab2/alive/sleeve/s1"
    assert k.estop() == "lab2/estop"
    assert k.parse_alive("lab2/alive/robot/rover2") == ("robot", "rover2")
    assert k.stream_of("lab2/robot/rover2/state") == "robot_state"
    assert k.stream_of("lab2/estop") == "estop"
    with pytest.raises(ValueError):
        Keys("bad/*")


def test_keys_parse_what_they_build():
    from protocol.keys import KeyParts, parse_key
    k = Keys("lab2/site")
    assert k.parse(k.robot_state("rover2")) == KeyParts("lab2/site", "robot", "rover2", "state")
    assert k.parse(k.sleeve_calibration_report("s1")).stream == "calibration"
    assert k.parse("other/robot/rover2/state") is None              # another namespace
    assert parse_key("other/robot/rover2/state").namespace == "other"  # a recording's, whatever it is
    assert parse_key("lab2/estop") is None and parse_key("a//b/c") is None
    assert k.all_robot_states() == "lab2/site/robot/*/state" and k.all_robot_cmds() == "lab2/site/robot/*/cmd"
    assert k.all_of("sleeve") == "lab2/site/sleeve/**" and k.bench("hop", "1") == "lab2/site/bench/hop/1"
    assert k.stream_of(k.estop()) == "estop" and k.stream_of(k.bench("x", "state")) is None
