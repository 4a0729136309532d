"""`sleevelink viz`: a recording becomes an .rrd that rerun verifies, with every kind of stream in it."""

from __future__ import annotations

import math
import subprocess

import numpy as np

from fleet.viz import rpy_quaternion
from protocol.frames import direction
from protocol.messages import (
    EmgBlock,
    Estop,
    GestureDecision,
    ImuSample,
    InterpreterState,
    Perception,
    RobotCommand,
    RobotEvent,
    RobotState,
    encode,
)
from tests.fleet.conftest import RERUN, rerun_env, sleevelink
from tests.fleet.recordings import write_recording

T = 1_800_000_000_000_000_000
ENTITIES = ("/sleeve/s1/emg", "/sleeve/s1/emg_std", "/sleeve/s1/gesture/confidence", "/sleeve/s1/gesture/rho_norm",
            "/sleeve/s1/gesture/decision", "/sleeve/s1/forearm", "/field/sleeve/s1/pointing",
            "/world/arm1/base", "/robot/arm1/joints", "/world/arm1/objects", "/robot/arm1/events",
            "/robot/arm1/cmd", "/interpreter/i1", "/estop")


def samples(ns: str = "sleevelink"):
    rng = np.random.default_rng(0)
    out = []
    for i in range(40):
        t = T + i * 25_000_000
        out += [
            (f"{ns}/sleeve/s1/emg", encode(EmgBlock(seq=i + 1, t_ns=t, samples=rng.normal(size=(25, 16)).astype(np.float32))), t),
            (f"{ns}/sleeve/s1/imu", encode(ImuSample(seq=i + 1, t_ns=t, forearm=(0.0, -20.0 + i, 10.0))), t),
            (f"{ns}/sleeve/s1/gesture", encode(GestureDecision(seq=i + 1, t_ns=t, class_name="fist", confidence=0.8,
                                                              rho=1.2, rho_norm=0.4)), t),
            (f"{ns}/robot/arm1/state", encode(RobotState(seq=i + 1, t_ns=t, kind="arm", pose=(0.1, 0, 0.3, 0, 0, 0.1),
                                                         joints=(0.1, 0.2, 0.3))), t),
        ]
    out += [
        (f"{ns}/robot/arm1/perception", encode(Perception(seq=1, t_ns=T, objects=(
            {"id": "a", "cls": "cube", "position": (0.5, 0.0, 0.1), "size": (0.05, 0.05, 0.05)},))), T + 1),
        (f"{ns}/robot/arm1/event", encode(RobotEvent(seq=1, t_ns=T, event="guard_tripped", detail="ledge")), T + 2),
        (f"{ns}/robot/arm1/cmd", encode(RobotCommand(seq=1, t_ns=T, ctype="MM", name="gripper",
                                                     args={"closure": 0.5})), T + 3),
        (f"{ns}/interpreter/i1/state", encode(InterpreterState(seq=1, t_ns=T, command_set="mm",
                                                               selected_robot="arm1")), T + 4),
        (f"{ns}/estop", encode(Estop(seq=1, t_ns=T, source="op", reason="test")), T + 5),
        (f"{ns}/sleeve/s1/gesture", b"\xc1 broken", T + 6),
    ]
    return out


def test_viz_writes_an_rrd_that_rerun_verifies(tmp_path):
    path = write_recording(tmp_path / "rec", samples(), "sleevelink")
    rrd = tmp_path / "out.rrd"
    r = sleevelink("viz", path, "-o", str(rrd))
    assert r.returncode == 0, r.stderr
    assert "165 messages logged, 1 skipped" in r.stderr
    v = subprocess.run([RERUN, "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=60,
                       env=rerun_env())
    assert v.returncode == 0, v.stdout + v.stderr
    printed = subprocess.run([RERUN, "rrd", "print", str(rrd)], capture_output=True, text=True, timeout=60,
                       env=rerun_env()).stdout
    for entity in ENTITIES:
        assert entity in printed, entity


def test_pointing_ray_and_pose_rotation():
    assert np.allclose(direction(0.0, 0.0), (1.0, 0.0, 0.0))
    assert np.allclose(direction(90.0, 0.0), (0.0, 0.0, 1.0), atol=1e-12)
    assert np.allclose(direction(0.0, 90.0), (0.0, 1.0, 0.0), atol=1e-12)
    x, y, z, w = rpy_quaternion(0.0, 0.0, math.pi / 2)  # a quarter turn about z
    assert np.allclose((x, y, z, w), (0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)))


def test_live_viz_logs_what_crosses_zenoh(procs, net, test_agent, tmp_path):
    import signal

    from tests.fleet.conftest import blocking_publisher, wait_status
    probe = test_agent(listen=True)
    rrd = tmp_path / "live.rrd"
    viz = procs("viz", "--live", "-o", str(rrd), "--id", "v1", "--namespace", net["ns"], "--connect", net["ep"])
    wait_status(probe, "viz", "v1", lambda s: s["logged"] == 0)
    pub = blocking_publisher(probe, f"{net['ns']}/sleeve/s1/gesture")
    for i in range(10):
        pub.put(encode(GestureDecision(seq=i + 1, t_ns=T + i, class_name="fist", confidence=0.5 + i / 20)))
    wait_status(probe, "viz", "v1", lambda s: s["logged"] == 10)
    viz.signal(signal.SIGTERM)
    rc, _out, err = viz.wait()
    assert rc == 0 and "10 messages logged" in err, err
    v = subprocess.run([RERUN, "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=60,
                       env=rerun_env())
    assert v.returncode == 0, v.stdout + v.stderr


def test_unwritable_rrd_is_named(tmp_path):
    path = write_recording(tmp_path / "rec", samples()[:4], "sleevelink")
    r = sleevelink("viz", path, "-o", "/proc/none/out.rrd")
    assert r.returncode == 2 and "sleevelink viz: /proc/none/out.rrd: Failed to create file" in r.stderr, r.stderr


def test_file_conversion_batches_scalars_and_ships_the_blueprint(tmp_path):
    import rerun as rr

    from fleet.viz import default_blueprint, from_file
    path = write_recording(tmp_path / "rec", samples(), "sleevelink")
    stream = rr.RecordingStream("test")
    stream.save(str(tmp_path / "b.rrd"), default_blueprint=default_blueprint(["s1"]))
    viz = from_file(path, stream)
    stream.flush()
    # 40 messages each on 9 scalar series (emg_std, forearm, upper_arm, 4 gesture, joints, velocity):
    # one send_columns per series, not one log per sample
    assert viz.batches.sent_calls == 9
    printed = subprocess.run([RERUN, "rrd", "print", "--verbose", str(tmp_path / "b.rrd")], capture_output=True,
                             text=True, timeout=60, env=rerun_env()).stdout
    # the blueprint store: EMG s1, gesture plot, gesture / state log, world, events = 5 views, made the default
    assert printed.count("@ViewBlueprint:display_name") == 5
    assert "make_default: true" in printed
