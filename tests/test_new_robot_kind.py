"""A robot kind and a command type that exist only in this file, plugged in without editing a package.

The drone below is a kinematic body in its own PyBullet world that follows a
trajectory: a new command type (TRAJ follow, its waypoints a list of 3-D
points) and one stored procedure (SP land). It is registered through the
public registry API (``robot_agents.registry.register``) and run by the
robots' own shell (``robot_agents.shell.run``) as a separate process:
``python -m tests.test_new_robot_kind --id drone1 ...``. Over real Zenoh, with
an interpreter process whose command set names it and a recorder process:

- its status lists its capabilities (TRAJ follow with its argument spec);
- the interpreter learns them from that status (``--ask-robots``), sends
  TRAJ follow when the operator makes a fist, and decodes the drone's states
  and events (none dropped as decode errors);
- the recorder files its states on a ``robot_state`` channel with their own
  publish times, and an independent MCAP reader decodes them as kind drone;
- a command set giving the drone a command it lacks (SP scan) is refused at
  load time with file:line, from the advertised table and from a file.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml

from protocol.capabilities import number, points
from protocol.keys import Keys
from protocol.messages import GestureDecision, ImuSample, RobotCommand, RobotState, decode, encode
from robot_agents.base import Rejected, RobotCore, command
from robot_agents.lease import CONTROL_COMMANDS
from robot_agents.params import RobotParams, param
from robot_agents.world import World

ARRIVED_M = 0.05
GATE = {("CTL", n) for n in CONTROL_COMMANDS}   # lease and confirmation: every kind takes them


@dataclass(frozen=True)
class DroneParams(RobotParams):
    max_speed: float = param(2.0, "m/s along the trajectory", 0.0, 10.0, open_lo=True)


class DroneCore(RobotCore):
    """Flies through waypoints at a constant speed; lands; stops on STOP, deadman or e-stop."""

    kind = "drone"
    default_world = "field.yaml"
    Params = DroneParams

    def __init__(self, rid: str, world: World | str | Path | None = None, params: DroneParams | None = None):
        super().__init__(rid, params)
        self.world = world if isinstance(world, World) else World.load(world or self.default_world)
        p = self.world.p
        shape = p.createCollisionShape(p.GEOM_SPHERE, radius=0.2)
        self.pos = np.array([0.0, 0.0, 1.0])
        self.body = p.createMultiBody(baseMass=0, baseCollisionShapeIndex=shape, basePosition=self.pos.tolist())
        self.path: list[np.ndarray] = []
        self.speed = 0.0
        self.mode = "hover"

    @command("TRAJ", "follow", args={"waypoints": points(3, -50.0, 50.0, max_len=32, doc="m, world frame"),
                                     "speed": number(0.1, 10.0, required=False, doc="m/s, default 1")},
             doc="fly through the waypoints in order")
    def _follow(self, cmd: RobotCommand, now_ns: int) -> list:
        speed = cmd.args.get("speed", 1.0)
        if speed > self.params.max_speed:
            raise Rejected(f"args.speed: {speed} is above --max-speed {self.params.max_speed}")
        self.path = [np.array(w) for w in cmd.args["waypoints"]]
        self.speed, self.mode = speed, "follow"
        return [self.event("procedure_started", "follow", procedure="follow", waypoints=len(self.path))]

    @command("SP", "land")
    def _land(self, cmd: RobotCommand, now_ns: int) -> list:
        self.path, self.speed, self.mode = [np.array([*self.pos[:2], 0.2])], 0.5, "land"
        return [self.event("procedure_started", "land", procedure="land")]

    def halt(self, reason: str) -> None:
        self.path = []
        self.mode = "estop" if reason == "estop" else "stopped"

    def physics_step(self, now_ns: int) -> list:
        events = []
        if self.path:
            to = self.path[0] - self.pos
            dist = float(np.linalg.norm(to))
            step = self.speed * self.dt
            self.pos = self.path[0].copy() if dist <= step else self.pos + to * (step / dist)
            if float(np.linalg.norm(self.path[0] - self.pos)) < ARRIVED_M:
                self.path.pop(0)
                if not self.path:
                    events.append(self.event("goal_reached", f"{self.mode} done", position=tuple(self.pos)))
                    self.mode = "hover"
        p = self.world.p
        p.resetBasePositionAndOrientation(self.body, self.pos.tolist(), (0, 0, 0, 1))
        p.stepSimulation()
        return events

    def state_fields(self) -> dict:
        return {"pose": (*self.pos.tolist(), 0.0, 0.0, 0.0), "mode": self.mode,
                "extra": {"waypoints_left": len(self.path)}}


# -- the drone as a process: the public registry, then the robots' own shell ---------------
def main(argv: list[str]) -> int:
    from robot_agents.registry import register
    from robot_agents.shell import run

    register(DroneCore)
    return run("drone", argv)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))


# -- in one process ---------------------------------------------------------------------------
T0 = 1_000_000_000_000_000_000


def _cmd(seq: int, t_ns: int, ctype: str, name: str, **args) -> RobotCommand:
    return RobotCommand(seq=seq, t_ns=t_ns, ctype=ctype, name=name, args=args, source="test", ttl_ms=500)


def test_the_drone_registers_through_the_public_api_and_its_table_is_its_handlers():
    from robot_agents import registry
    from robot_agents.shell import build_core, build_parser

    registry.register(DroneCore)
    assert "drone" in registry.kinds() and registry.core_class("drone") is DroneCore
    caps = registry.capabilities("drone")
    assert set(caps.commands) == {("TRAJ", "follow"), ("SP", "land"), ("STOP", "stop"), *GATE}
    assert caps.get("TRAJ", "follow").to_json()["args"]["waypoints"] == {
        "type": "points", "min": -50.0, "max": 50.0, "size": 3, "max_len": 32, "doc": "m, world frame"}
    with pytest.raises(ValueError, match="built in"):
        registry.register(type("Rover2", (DroneCore,), {"kind": "rover"}))

    core = build_core("drone", build_parser("drone").parse_args(["--id", "d0", "--max-speed", "3"]))
    assert isinstance(core, DroneCore) and core.params == DroneParams(max_speed=3.0)
    core.now_ns = T0
    events = core.handle(_cmd(1, T0, "TRAJ", "follow", waypoints=[[1.0, 0.0, 1.0], [1.0, 1.0, 1.0]], speed=2.0), T0)
    assert [e.event for e in events] == ["lease_granted", "procedure_started"]  # the first source holds it
    events = core.run(1.5)
    assert [e.event for e in events] == ["goal_reached"]
    assert core.state().pose[:3] == pytest.approx((1.0, 1.0, 1.0), abs=ARRIVED_M)
    assert core.state().kind == "drone" and decode(encode(core.state())).kind == "drone"
    later = core.now_ns
    bad = core.handle(_cmd(2, later, "TRAJ", "follow", waypoints=[[1.0, 99.0, 1.0]]), later)
    assert bad[0].event == "cmd_rejected" and bad[0].detail.startswith("args.waypoints[0][1]: 99.0 out of range")
    lacks = core.handle(_cmd(3, later, "PG", "pick", object_id="can"), later)
    assert lacks[0].event == "cmd_rejected" and "a drone takes no PG pick command" in lacks[0].detail
    core.world.close()


# -- over Zenoh, in separate processes --------------------------------------------------------
SETS = """\
vocabulary: biosleeve16
robots:
  drone1: {kind: drone}
select:
  gestures: {}
initial_set: drone1
sets:
  drone1:
    robot: drone1
    rules:
      - {gesture: fist, type: TRAJ, command: follow,
         args: {waypoints: [[1.0, 0.0, 1.0], [1.0, 1.0, 1.5]], speed: 2.0}}
      - {gesture: open_hand, type: SP, command: land}
"""


def _status(session, keys: Keys, kind: str, aid: str, timeout: float = 60.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for r in session.get(keys.status(kind, aid), timeout=1.0):
            if r.ok is not None:
                return json.loads(r.ok.payload.to_bytes())
        time.sleep(0.2)
    raise AssertionError(f"no status from {kind} {aid} within {timeout} s")


def _wait(pred, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = pred()
        if got:
            return got
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


@pytest.mark.slow
def test_a_drone_defined_here_is_driven_end_to_end_over_zenoh(procs, tmp_path):
    from runtime.session import ZenohSettings
    from tests.conftest import endpoint, free_port

    ns = f"drone{os.getpid()}"
    keys = Keys(ns)
    a, b, c = free_port(), free_port(), free_port()
    common = ["--namespace", ns, "--log-level", "WARNING"]
    drone = procs.start([sys.executable, "-m", "tests.test_new_robot_kind", "--id", "drone1",
                         "--listen", endpoint(a), "--state-hz", "25", *common])
    session = ZenohSettings(connect=[endpoint(a)]).open()
    try:
        st = _status(session, keys, "robot", "drone1")
        # its status lists its capabilities, with the new command type's argument spec
        assert st["robot_kind"] == "drone"
        table = {(cmd["type"], cmd["name"]): cmd for cmd in st["capabilities"]["commands"]}
        assert set(table) == {("TRAJ", "follow"), ("SP", "land"), ("STOP", "stop"), *GATE}
        assert table[("TRAJ", "follow")]["args"]["waypoints"]["type"] == "points"

        # a command set giving the drone what it lacks is refused at load time, file:line
        bad = tmp_path / "bad.yaml"
        bad.write_text(SETS.replace("type: SP, command: land", "type: SP, command: scan"))
        line = next(i for i, t in enumerate(bad.read_text().splitlines(), 1) if "command: scan" in t)
        want = f"{bad}:{line}: sets.drone1.rules[1].command: robot drone1 (kind drone) takes no SP scan command"
        asked = procs.sleevelink("interpreter", "--id", "i-bad", "--command-sets", str(bad), "--ask-robots", "30",
                                 "--connect", endpoint(a), *common)
        out, _ = asked.communicate(timeout=90)
        assert asked.returncode == 2 and want in out and "Traceback" not in out, out
        kinds_file = tmp_path / "drone_kind.yaml"   # the same table, kept as a file
        kinds_file.write_text(yaml.safe_dump(st["capabilities"]))
        checked = procs.sleevelink("interpreter", "--check", "--command-sets", str(bad),
                                   "--robot-kinds", str(kinds_file))
        out, _ = checked.communicate(timeout=90)
        assert checked.returncode == 2 and want in out, out
        no_table = procs.sleevelink("interpreter", "--check", "--command-sets", str(bad))
        out, _ = no_table.communicate(timeout=90)
        assert no_table.returncode == 2 and "no capability table for robot kind 'drone'" in out, out

        # the good set: the interpreter learns the drone's table from its status
        good = tmp_path / "drone.yaml"
        good.write_text(SETS)
        procs.sleevelink("interpreter", "--id", "i1", "--sleeve", "s1", "--command-sets", str(good),
                         "--ask-robots", "30", "--listen", endpoint(b), "--connect", endpoint(a), *common)
        rec_dir = tmp_path / "rec"
        rec = procs.sleevelink("record", "--id", "rec", "--out", str(rec_dir), "--chunk-s", "0.2",
                               "--listen", endpoint(c), "--connect", endpoint(a), "--connect", endpoint(b),
                               *common)
        session.close()
        session = ZenohSettings(connect=[endpoint(a), endpoint(b), endpoint(c)]).open()
        _status(session, keys, "interpreter", "i1")
        _status(session, keys, "recorder", "rec")
        time.sleep(1.0)  # the interpreter's and recorder's subscriptions reach the others

        cmds: list[RobotCommand] = []
        session.declare_subscriber(keys.robot_cmd("drone1"),
                                   lambda s: cmds.append(decode(s.payload.to_bytes(), RobotCommand)))
        gesture = session.declare_publisher(keys.sleeve_gesture("s1"))
        imu = session.declare_publisher(keys.sleeve_imu("s1"))
        for _ in range(5):                       # a fist held over the debounce: TRAJ follow, once
            t = time.time_ns()
            imu.put(encode(ImuSample(t_ns=t, forearm=(0.0, 0.0, 0.0))))
            gesture.put(encode(GestureDecision(t_ns=t + 1, class_name="fist")))
            time.sleep(0.03)
        _wait(lambda: [m for m in cmds if m.ctype != "CTL"], 60, "the interpreter's TRAJ follow")
        motion = [m for m in cmds if m.ctype != "CTL"]   # CTL: the interpreter's lease renewals
        assert [(m.ctype, m.name) for m in motion] == [("TRAJ", "follow")]
        assert motion[0].args["waypoints"] == [[1.0, 0.0, 1.0], [1.0, 1.0, 1.5]]

        st = _wait(lambda: (s := _status(session, keys, "robot", "drone1"))["counters"]["applied"] >= 1
                   and s["mode"] == "hover" and s, 30, "the drone to fly the trajectory")
        assert st["pose"][:3] == pytest.approx([1.0, 1.0, 1.5], abs=ARRIVED_M)
        assert st["counters"]["rejected"] == 0

        # the interpreter decoded the drone's states and events: received, none dropped
        state_key, event_key = keys.robot_state("drone1"), keys.robot_event("drone1")
        interp = _wait(lambda: (s := _status(session, keys, "interpreter", "i1"))["messages_in"].get(state_key, 0)
                       > 25 and s, 20, "drone states at the interpreter")
        assert interp["messages_in"].get(event_key, 0) >= 2      # procedure_started, goal_reached
        assert interp["decode_errors"] == 0 and interp["handler_errors"] == 0, interp
        assert interp["counts"].get("bad_input", 0) == 0 and interp["last_command"]["ctype"] == "TRAJ"
    finally:
        session.close()

    # the recorder filed the drone's states with their own publish times; read back independently
    rec.send_signal(signal.SIGTERM)
    rec.wait(timeout=30)
    from mcap.reader import make_reader

    states, types = [], {}
    for path in sorted(rec_dir.glob("*.mcap")):
        with open(path, "rb") as f:
            for _schema, channel, message in make_reader(f).iter_messages():
                types[channel.topic] = channel.metadata.get("type")
                if channel.topic == state_key:
                    m = decode(message.data, RobotState)
                    assert message.publish_time == m.t_ns   # from the envelope, not the receive time
                    states.append(m)
    assert types[state_key] == "robot_state" and types[keys.robot_cmd("drone1")] == "robot_cmd"
    assert len(states) > 25 and {m.kind for m in states} == {"drone"}
    assert max(m.pose[2] for m in states) == pytest.approx(1.5, abs=ARRIVED_M)
    drone.send_signal(signal.SIGTERM)


def test_an_installed_plugin_kind_is_found_by_its_entry_point(procs, tmp_path):
    """A distribution declaring `drone = ...` in the group sleevelink.robot_kinds needs no registration."""
    dist = tmp_path / "sleevelink_drone-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: sleevelink-drone\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[sleevelink.robot_kinds]\ndrone = tests.test_new_robot_kind:DroneCore\n")
    env = {"PYTHONPATH": os.pathsep.join([str(tmp_path), str(Path(__file__).resolve().parents[1])])}
    p = procs.sleevelink("robot", "--capabilities", "drone", env=env, stderr=subprocess.DEVNULL)
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 0, out
    table = yaml.safe_load(out)["kinds"][0]
    assert table["kind"] == "drone" and {c["type"] for c in table["commands"]} == {"TRAJ", "SP", "STOP", "CTL"}
    p = procs.sleevelink("robot", "--help", env=env)
    assert "rover,arm,hand,drone" in p.communicate(timeout=60)[0]
