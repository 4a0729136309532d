"""The interpreter's pure core: gestures + arm angles (+ robot perception and events) -> commands.

``Interpreter.step(message, origin)`` returns ``[(target, Message)]`` where
target is ``("cmd", robot_id)``, ``("feedback", sleeve_id)`` or
``("state", interpreter_id)``. It reads only the messages' own timestamps, so
a recorded stream stepped twice gives the same outputs (seed 000 §IV; seed
002 §2.3; seed 001 §IV; seed 004 §2.4.4).
"""

from __future__ import annotations

from collections import Counter
from typing import Any

import msgspec
import numpy as np

from protocol.messages import (
    EmgBlock,
    Feedback,
    GestureDecision,
    ImuSample,
    InterpreterState,
    Message,
    Perception,
    RobotCommand,
    RobotEvent,
    RobotState,
)

from .clutch import Clutch
from .config import MM_EE, VJ_DIRECTIONS, Channel, CommandSet, GraspConfig, InterpreterConfig, RobotConfig, Rule, check_channels
from .fsm import FsmTeleop
from .geometry import choose_object, direction, hand_position, ray_ground, rpy_matrix
from .grasp import GraspController, grasp_channels
from .intent import IntentFilter
from .speed import decision_speed
from .stabilise import Stabiliser

Target = tuple[str, str]
Output = list[tuple[Target, Message]]
FAILURE_EVENTS = ("guard_tripped", "procedure_failed", "goal_failed", "cmd_rejected", "estop")
FORCE_CUE_S = 0.5                     # each force cue lasts this long ...
FORCE_RENEW_NS = 400_000_000          # ... and is renewed this often while the grip holds
PITCH_BIN_MARGIN_DEG = 5.0            # sleeve and interpreter bins are compared this far from an edge
MOTION_TYPES = ("MM", "VJ", "SP", "PG", "FSM")
LEASE_CUE_S = 0.3
LEASE_STATES = {"lease_granted": "held", "lease_taken_over": "held", "lease_released": "released",
                "lease_expired": "expired"}


class Interpreter:
    def __init__(self, cfg: InterpreterConfig, iid: str = "i1", sleeve: str = "s1"):
        self.cfg = cfg
        self.iid = iid
        self.sleeve = sleeve
        self.set_name = cfg.initial_set
        self.now_ns = 0                          # newest sleeve timestamp seen
        self.imu: ImuSample | None = None        # last valid arm angles
        self.last_decision_t_ns = -1
        self.hold_key: tuple | None = None       # (what, gesture, rule) held over consecutive windows
        self.hold_count = 0
        self.continuous: tuple | None = None     # (ctype, name) of the continuous command now streaming
        self.stream_lost = False                 # the sleeve announced its EMG stream lost
        self.cmd_seq: Counter = Counter()
        self.objects: dict[str, tuple] = {}
        self.poses: dict[str, tuple] = {}
        self.counts: Counter = Counter()
        self.last_command: dict[str, Any] = {}
        self.last_error = ""
        self.mm_ref: tuple | None = None         # (hand position, end-effector position) at MM entry
        self.force_cue: tuple = (0.0, 0)         # (intensity, t_ns) of the last grasp-force cue
        self.yaw_bias_deg = 0.0                  # the IMU's yaw drift as the last heading re-zero measured it
        self.rezeros: list[dict] = []            # every re-zero: when, on which robot, what it measured
        self._emitted_state: tuple | None = None
        self.intent = IntentFilter(cfg.intent, cfg.vocabulary.rest, cfg.safety.min_confidence)
        self.pending: dict[str, dict] = {}       # robot -> the autonomous command waiting for a confirm
        self.leases: dict[str, str] = {}         # robot -> what its lease is for this interpreter
        self.last_cmd_ns: dict[str, int] = {}    # robot -> stamp of the last command sent to it
        self.emg_levels: dict[str, list] | None = None  # the sleeve calibration's, for the grasp
        self.emg_levels_model = ""               # ... and the model it came with
        self.grasp_sets = self._grasp_sets()     # set -> its grasp config with channels, or why none yet
        self._enter_set()

    # -- public -------------------------------------------------------------
    @property
    def active(self) -> CommandSet:
        return self.cfg.sets[self.set_name]

    @property
    def robot(self) -> RobotConfig:
        return self.cfg.robots[self.active.robot]

    def fsm_label(self) -> str:
        return self.fsm.mode.label() if self.fsm else ""

    def step(self, msg: Message, origin: str = "") -> Output:
        """One message in; commands, feedback and a state change out. Never raises on bad input."""
        out: Output = []
        try:
            if isinstance(msg, GestureDecision):
                self._on_gesture(msg, out)
                self._renew_lease(out)
            elif isinstance(msg, ImuSample):
                self._on_imu(msg)
            elif isinstance(msg, EmgBlock):
                self._on_emg(msg, out)
            elif isinstance(msg, Perception):
                self.objects[origin] = msg.objects
            elif isinstance(msg, RobotState):
                self.poses[origin] = msg.pose
                self._on_force(_state_force(msg), origin, msg.t_ns, out)
            elif isinstance(msg, RobotEvent):
                self._on_event(msg, origin, out)
            else:
                self._reject("unexpected_message", f"{type(msg).__name__} is not an interpreter input")
        except ValueError as e:
            self._reject("bad_input", f"{type(msg).__name__}: {e}")
        if not self.clutch.engaged:
            out = self._clutch_guard(out)
        self._state_if_changed(msg.t_ns, out)
        return out

    def state_message(self, t_ns: int) -> InterpreterState:
        return InterpreterState(t_ns=t_ns, sleeve=self.sleeve, command_set=self.set_name,
                                selected_robot=self.active.robot, fsm_state=self.fsm_label(),
                                last_command=dict(self.last_command))

    def status(self) -> dict[str, Any]:
        return {"command_set": self.set_name, "selected_robot": self.active.robot,
                "fsm_state": self.fsm_label(), "counts": dict(self.counts),
                "commands_by_robot": dict(self.cmd_seq), "last_command": dict(self.last_command),
                "clutch": self.clutch.state, "clutch_blocked": self.clutch.blocked,
                "pending": {r: dict(p) for r, p in self.pending.items()}, "leases": dict(self.leases),
                "intent": self.intent.status(), "interpreter_error": self.last_error,
                "heading": self._heading_status(), **({"fsm": self.fsm.report()} if self.fsm else {}),
                **self._grasp_status()}

    # -- inputs -------------------------------------------------------------
    def _reject(self, what: str, why: str) -> None:
        self.counts[what] += 1
        self.last_error = why

    def _on_imu(self, m: ImuSample) -> None:
        if not all(np.isfinite(m.forearm)) or not all(np.isfinite(m.upper_arm)):
            # seed 001 §V: on invalid tracking keep the last valid angles
            self._reject("invalid_imu", f"imu at {m.t_ns}: an arm angle is not finite {m.forearm} {m.upper_arm}")
            return
        self.now_ns = max(self.now_ns, m.t_ns)
        if self.imu is None or m.t_ns >= self.imu.t_ns:
            self.imu = m
        self.counts["imu"] += 1

    def _angles(self, t_ns: int) -> ImuSample | None:
        """The latest valid arm angles, unless lost (older than max_imu_age_ms at t_ns)."""
        if self.imu is None or t_ns - self.imu.t_ns > self.cfg.safety.max_imu_age_ms * 1e6:
            return None
        return self.imu

    def _accept(self, d: GestureDecision) -> bool:
        s = self.cfg.safety
        if d.class_name not in self.cfg.vocabulary.names:
            self._reject("unknown_gesture", f"decision at {d.t_ns}: gesture {d.class_name!r} is not in "
                                            f"vocabulary {self.cfg.vocabulary.name}")
            return False
        if d.t_ns <= self.last_decision_t_ns:
            self._reject("out_of_order", f"decision at {d.t_ns} is not after the last one at "
                                         f"{self.last_decision_t_ns}")
            return False
        self.now_ns = max(self.now_ns, d.t_ns)
        if self.now_ns - d.t_ns > s.max_decision_age_ms * 1e6:
            self._reject("stale", f"decision at {d.t_ns} is {(self.now_ns - d.t_ns) / 1e6:.0f} ms older "
                                  f"than the newest input (max {s.max_decision_age_ms:g} ms)")
            return False
        return True

    def _hold(self, key: tuple) -> int:
        """Consecutive windows the same (gesture, rule) has been held, this one included."""
        self.hold_count = self.hold_count + 1 if key == self.hold_key else 1
        self.hold_key = key
        return self.hold_count

    def _on_gesture(self, d: GestureDecision, out: Output) -> None:
        if not self._accept(d):
            return
        prev_t = self.last_decision_t_ns
        self.last_decision_t_ns = d.t_ns
        self.counts["decisions"] += 1
        if d.rejected and d.reason == "stream_lost":
            self._on_stream_lost(d, out)
            return
        self.stream_lost = False
        s = self.cfg.safety
        gesture = self.intent.step(d.class_name, d.confidence, d.rejected, d.t_ns, d.rho_norm)  # unsure: rest
        angles = self._angles(d.t_ns)
        pitch = angles.forearm[1] if angles is not None else None
        if self._control_pose(gesture, pitch, d, out):
            return
        if pitch is not None and pitch > self.cfg.select_min_pitch_deg:
            self._select_pose(gesture, d, out)
            return
        if not self.clutch.engaged:  # nothing but the control poses and set selection
            self._hold(("disengaged", gesture, None))
            if self.continuous:
                self._end_continuous(d, out)
            return
        cs = self.active
        if self._heading_gesture(gesture):
            if self.continuous:
                self._end_continuous(d, out)
            if self._hold(("heading", gesture, None)) == self.cfg.heading.hold_windows:
                self._rezero(d, angles, out)
            return
        if cs.fsm is not None:
            dt = (d.t_ns - prev_t) / 1e9 if prev_t >= 0 else 1.0 / cs.fsm.rate_hz
            self._fsm_decision(gesture, d, min(max(dt, 0.0), 0.1), out)
            return
        self._check_pitch_bin(gesture, d, pitch)
        match = cs.rule_for(gesture, pitch, d.pitch_bin)
        count = self._hold(("rule", gesture, match[0] if match else None))
        rule = match[1] if match else None
        follow = cs.grasp is not None and cs.grasp.follow_arm  # seed 001: the arm follows throughout
        stream = MM_EE if follow else (rule.sends if rule is not None and rule.continuous else None)
        if self.continuous and self.continuous != stream:
            self._end_continuous(d, out)
        # a continuous command goes out every window it is held from its onset on; any other
        # once, at its onset (the debounce)
        if rule is not None and (count >= rule.onset(s.debounce_windows) if rule.continuous
                                 else count == rule.onset(s.debounce_windows)):
            SENDERS.get(rule.sends, Interpreter._fixed)(self, rule, d, angles, out)
            if rule.continuous and rule.sends != MM_EE:
                self.continuous = rule.sends
        if follow:
            self._follow(d, angles, out)

    def _on_stream_lost(self, d: GestureDecision, out: Output) -> None:
        """The sleeve lost its EMG: stop the robot now rather than wait for its deadman."""
        self.counts["stream_lost"] += 1
        self.hold_key, self.hold_count = None, 0
        if self.stream_lost:
            return
        self.stream_lost = True
        self.continuous = None
        self.mm_ref = None
        out.append(self._cmd(self.active.robot, "STOP", "stop", {}, d.t_ns))
        out.append(self._feedback(d.t_ns, "vibration", 1.0, self.cfg.feedback.switch_cue_s, "sleeve stream lost"))

    def _check_pitch_bin(self, gesture: str, d: GestureDecision, pitch: float | None) -> None:
        """Seed 000 §III bins come from the sleeve: say so when they are missing, or when they
        disagree with this command set's edges (a sleeve run with other --pitch-edges)."""
        bins = self.cfg.pitch_bins
        if d.pitch_bin < 0 or bins is None:
            if bins is not None and any(r.pitch_bin is not None and r.gesture == gesture for r in self.active.rules):
                self._reject("no_pitch_bin", f"decision at {d.t_ns}: {gesture} has rules by pitch bin but the "
                                             f"sleeve sends none (run it with --pitch-edges "
                                             f"{','.join(f'{e:g}' for e in bins.edges)})")
            return
        if d.pitch_bin >= len(bins.names) > 0:
            self._reject("pitch_bin_mismatch", f"decision at {d.t_ns}: pitch bin {d.pitch_bin}, the command set "
                                               f"names {len(bins.names)} ({', '.join(bins.names)})")
        elif pitch is not None and bins.edges and min(abs(pitch - e) for e in bins.edges) > PITCH_BIN_MARGIN_DEG \
                and bins.bin_of(pitch) != d.pitch_bin:
            self._reject("pitch_bin_mismatch", f"decision at {d.t_ns}: sleeve pitch bin {d.pitch_bin}, but pitch "
                                               f"{pitch:.0f} deg is in bin {bins.bin_of(pitch)} "
                                               f"({bins.names[bins.bin_of(pitch)]})")

    # -- CS, seed 000 eq. 6 -----------------------------------------------
    def _select_pose(self, gesture: str, d: GestureDecision, out: Output) -> None:
        """Forearm vertical: gesture s_i selects command set i; nothing else is commanded."""
        count = self._hold(("CS", gesture, None))
        if self.continuous:
            self._end_continuous(d, out)
        target = self.cfg.select.get(gesture)
        if target is not None and count == self.cfg.safety.debounce_windows:
            self._switch(target, d, out)

    def _switch(self, name: str, d: GestureDecision, out: Output) -> None:
        old = self.active.robot
        self.set_name = name
        self.counts["set_switches"] += 1
        if self.active.robot != old:
            # free the robot left behind for others; a stored procedure or goal it runs carries on
            # (seed 000 §III: autonomy "instead of demanding the user's continuous attention"), a
            # continuous stream has had its explicit stop (_end_continuous) and the deadman besides
            out.append(self._cmd(old, "CTL", "release", {}, d.t_ns))
            self.last_cmd_ns.pop(old, None)
            self.leases.pop(old, None)
        self._enter_set()
        out.append(self._feedback(d.t_ns, "vibration", 1.0, self.cfg.feedback.switch_cue_s,
                                  f"command set {name}: robot {self.active.robot}"))

    def _enter_set(self) -> None:
        cs = self.active
        self.clutch = Clutch(cs.controls)
        self.continuous = None
        self.mm_ref = None
        self.fsm = FsmTeleop(cs.fsm) if cs.fsm is not None else None
        self.grasp = None
        if cs.grasp is not None:
            self._enter_grasp()
        m = self.robot.mimic
        self.stab = Stabiliser(m.average_samples, m.min_interval_s, m.deadband_m,
                               m.workspace_min, m.workspace_max)

    def _end_continuous(self, d: GestureDecision, out: Output) -> None:
        """The stream ends: its type's stop (e.g. VJ stop) when the robot declares one."""
        stop = (self.continuous[0], "stop")
        if stop in self.robot.capabilities and stop != self.continuous:
            out.append(self._cmd(self.active.robot, *stop, {}, d.t_ns))  # release -> explicit stop
        self.continuous = None
        self.mm_ref = None

    # -- a command with the rule's fixed args (SP, MM fingers / gripper, any new type) ----------
    def _fixed(self, rule: Rule, d: GestureDecision, angles: ImuSample | None, out: Output) -> None:
        out.append(self._autonomy(self.active.robot, *rule.sends, dict(rule.args), d, out))

    # -- VJ, seed 000 eq. 1 -------------------------------------------------
    def _vj(self, rule: Rule, d: GestureDecision, angles: ImuSample | None, out: Output) -> None:
        v = decision_speed(d.rho, d.rho_norm, d.rho_min, d.rho_max, *rule.speed)
        which, sign = VJ_DIRECTIONS[rule.command]
        args = {"linear": 0.0, "angular": 0.0, which: sign * v}
        out.append(self._cmd(self.active.robot, "VJ", "drive", args, d.t_ns))

    # -- MM, seed 000 §IV-A -------------------------------------------------
    def _mm_ee(self, rule: Rule, d: GestureDecision, angles: ImuSample | None, out: Output) -> None:
        self._follow(d, angles, out)

    def _follow(self, d: GestureDecision, angles: ImuSample | None, out: Output) -> None:
        """End effector = reference + scaled change of the operator's hand since MM entry."""
        m = self.robot.mimic
        hand = None
        if angles is not None:
            hand = hand_position(self._yawed(angles.forearm), self._yawed(angles.upper_arm),
                                 m.alpha * m.link_length_m)
        if self.continuous != MM_EE or self.mm_ref is None:
            if hand is None:
                return  # no reference can be taken without arm angles
            pose = self.poses.get(self.active.robot)
            ee = np.asarray(pose[:3] if pose is not None else m.ee_home, float)
            self.mm_ref = (hand, ee)
            self.stab.reset()
            self.continuous = MM_EE
        target = None if hand is None else self.mm_ref[1] + (hand - self.mm_ref[0])
        ee = self.stab.step(target, d.t_ns)  # None hand: seed 001 hold-last-valid inside
        if ee is not None:
            out.append(self._cmd(self.active.robot, "MM", "ee", {"position": ee.tolist()}, d.t_ns))

    def _yawed(self, rpy: tuple) -> tuple:
        """Arm angles with yaw measured from this robot's world +x, the IMU's drift removed."""
        return (rpy[0], rpy[1], _wrap(rpy[2] - self.robot.yaw_offset_deg - self.yaw_bias_deg))

    # -- heading re-zero --------------------------------------------------------
    def _heading_gesture(self, gesture: str) -> bool:
        """The re-zero gesture, where the active set does not map it to anything else."""
        cs = self.active
        return (gesture == self.cfg.heading.gesture and self.robot.kind in ("rover", "arm")
                and not any(r.gesture == gesture for r in cs.rules)
                and not (cs.fsm is not None and gesture in cs.fsm.roles))

    def _rezero(self, d: GestureDecision, angles: ImuSample | None, out: Output) -> None:
        """The operator points at the selected robot: the bearing from the shoulder to the robot's
        reported position is what the yaw should read; the difference is the IMU's drift."""
        robot, pose = self.robot, self.poses.get(self.active.robot)
        if angles is None or pose is None:
            why = "no arm angles" if angles is None else f"no pose from {robot.id} yet"
            self.counts["rezero_refused"] += 1
            out.append(self._feedback(d.t_ns, "text", 0.0, 0.0, f"heading re-zero refused: {why}"))
            return
        dx, dy = pose[0] - robot.shoulder[0], pose[1] - robot.shoulder[1]
        expected = float(np.degrees(np.arctan2(dy, dx)))
        measured = float(angles.forearm[2])
        bias = _wrap(measured - robot.yaw_offset_deg - expected)
        prev_t = self.rezeros[-1]["t_ns"] if self.rezeros else None
        change = _wrap(bias - self.yaw_bias_deg)
        self.yaw_bias_deg = bias
        rec = {"t_ns": d.t_ns, "robot": robot.id, "measured_yaw_deg": round(measured, 3),
               "expected_yaw_deg": round(expected, 3), "bias_deg": round(bias, 3), "correction_deg": round(change, 3),
               "drift_deg_per_min": round(change / ((d.t_ns - prev_t) / 60e9), 3) if prev_t else None}
        self.rezeros.append(rec)
        self.counts["rezeros"] += 1
        self.last_command = {"robot": robot.id, "ctype": "CS", "name": "rezero_heading", **rec}
        out.append(self._feedback(d.t_ns, "vibration", 1.0, self.cfg.feedback.switch_cue_s,
                                  f"heading re-zeroed on {robot.id}: yaw bias {bias:+.1f} deg "
                                  f"({change:+.1f} since the last)"))

    def _heading_status(self) -> dict[str, Any]:
        """The drift as re-zeros measured it: bias now, and each correction with its rate."""
        return {"gesture": self.cfg.heading.gesture or "", "yaw_bias_deg": round(self.yaw_bias_deg, 3),
                "rezeros": len(self.rezeros), "last": dict(self.rezeros[-1]) if self.rezeros else {}}

    # -- PG, seed 000 §IV-D, eqs. 3-5 --------------------------------------
    def _pointing(self, d: GestureDecision, angles: ImuSample | None, out: Output):
        """(shoulder, unit pointing direction) in the robot's world frame, or None."""
        if angles is None:
            self._pg_rejected(d, "no arm angles", out)
            return None
        a = self._yawed(angles.forearm)
        return np.asarray(self.robot.shoulder, float), direction(a[1], a[2])

    def _pg_goal(self, rule: Rule, d: GestureDecision, angles: ImuSample | None, out: Output) -> None:
        """Ray-ground intersection: the goal where the forearm points (eqs. 3-4)."""
        robot, ray = self.robot, self._pointing(d, angles, out)
        if ray is None:
            return
        hit = ray_ground(*ray, robot.ground_z, robot.max_range_m)
        if hit.goal is None:
            self._pg_rejected(d, hit.reason, out)
            return
        out.append(self._autonomy(robot.id, "PG", "goal", {"position": hit.goal.tolist()}, d, out))

    def _pg_pick(self, rule: Rule, d: GestureDecision, angles: ImuSample | None, out: Output) -> None:
        """The perceived object closest in angle to the pointing ray, within gamma (eq. 5)."""
        robot, ray = self.robot, self._pointing(d, angles, out)
        if ray is None:
            return
        objects = self.objects.get(robot.id, ())
        j, score = choose_object(*ray, np.array([o["position"] for o in objects]).reshape(-1, 3),
                                 robot.gamma_deg)
        if j is None:
            self.counts["pg_no_object"] += 1
            out.append(self._feedback(d.t_ns, "text", 0.0, 0.0, f"no object: best cosine {score:.3f} "
                                      f"is not above cos({robot.gamma_deg:g} deg) among {len(objects)}"))
            return
        out.append(self._autonomy(robot.id, "PG", "pick", {"object_id": objects[j]["id"]}, d, out))

    def _autonomy(self, robot: str, ctype: str, name: str, args: dict, d: GestureDecision, out: Output) -> tuple:
        """An SP or PG command; sent pending when the set wants a confirm first (clutch.py)."""
        c = self.active.controls
        if ctype not in c.confirm_types:
            return self._cmd(robot, ctype, name, args, d.t_ns)
        args = {**args, "confirm": "pending", "confirm_timeout_ms": c.confirm_timeout_ms}
        self.pending[robot] = {"ctype": ctype, "name": name, "t_ns": d.t_ns,
                               "expires_t_ns": d.t_ns + int(c.confirm_timeout_ms * 1e6)}
        pose = c.pose_of("confirm")
        out.append(self._feedback(d.t_ns, "vibration", 0.5, LEASE_CUE_S,
                                  f"{ctype} {name} pending: confirm with {pose.describe() if pose else '?'} "
                                  f"within {c.confirm_timeout_ms / 1000:g} s"))
        return self._cmd(robot, ctype, name, args, d.t_ns)

    # -- control poses: clutch, confirm, cancel, take over (clutch.py) -------
    def _control_pose(self, gesture: str, pitch: float | None, d: GestureDecision, out: Output) -> bool:
        action = self.active.controls.action(gesture, pitch, self.clutch.engaged)
        if action is None:
            return False
        count = self._hold(("control", gesture, None))
        if self.continuous:
            self._end_continuous(d, out)
        if count == self.cfg.safety.debounce_windows:
            CONTROL_ACTIONS[action](self, d, out)
        return True

    def _clutch_to(self, engaged: bool, d: GestureDecision, out: Output) -> None:
        if self.clutch.set(engaged):
            self.counts["clutch_changes"] += 1
            out.append(self._feedback(d.t_ns, "vibration", 1.0 if engaged else 0.4, self.cfg.feedback.switch_cue_s,
                                      f"clutch {self.clutch.state}: {self.active.robot}"))

    def _confirm(self, d: GestureDecision, out: Output) -> None:
        robot = self.active.robot
        p = self.pending.pop(robot, None)
        if p is None or d.t_ns > p["expires_t_ns"]:
            out.append(self._feedback(d.t_ns, "text", 0.0, 0.0, f"{robot}: nothing to confirm"))
            return
        out.append(self._cmd(robot, "CTL", "confirm", {}, d.t_ns))
        out.append(self._feedback(d.t_ns, "vibration", 1.0, self.cfg.feedback.switch_cue_s,
                                  f"{robot}: {p['ctype']} {p['name']} confirmed"))

    def _cancel(self, d: GestureDecision, out: Output) -> None:
        robot = self.active.robot
        self.pending.pop(robot, None)
        out.append(self._cmd(robot, "CTL", "cancel", {}, d.t_ns))
        out.append(self._feedback(d.t_ns, "vibration", 0.4, self.cfg.feedback.switch_cue_s, f"{robot}: cancelled"))

    def _take_over(self, d: GestureDecision, out: Output) -> None:
        robot = self.active.robot
        out.append(self._cmd(robot, "CTL", "take_over", {}, d.t_ns))
        out.append(self._feedback(d.t_ns, "text", 0.0, 0.0, f"{robot}: take-over requested"))

    def _clutch_guard(self, out: Output) -> Output:
        """While disengaged no motion command leaves, whichever path made it (rules, grasp, FSM)."""
        kept = []
        for target, msg in out:
            if target[0] == "cmd" and msg.ctype in MOTION_TYPES and msg.name != "stop":
                self.clutch.blocked += 1
                continue
            kept.append((target, msg))
        return kept

    def _renew_lease(self, out: Output) -> None:
        """An operator who only rests keeps the robot: the lease expires on silence otherwise."""
        robot = self.active.robot
        last = self.last_cmd_ns.get(robot)
        if last is not None and self.now_ns - last >= self.cfg.safety.lease_renew_ms * 1e6:
            out.append(self._cmd(robot, "CTL", "renew", {}, self.now_ns))

    def _on_lease(self, e: RobotEvent, origin: str, out: Output) -> None:
        holder, me = e.data.get("holder", ""), self.iid
        if e.event == "lease_refused" and e.data.get("refused") == me:
            self.leases[origin] = f"refused: leased by {holder}"
            self.counts["lease_refused"] += 1
            out.append(self._feedback(e.t_ns, "vibration", 1.0, LEASE_CUE_S,
                                      f"{origin} is leased by {holder}: not yours to command"))
        elif e.event == "lease_taken_over" and e.data.get("previous") == me:
            self.leases[origin] = f"taken over by {holder}"
            out.append(self._feedback(e.t_ns, "vibration", 1.0, LEASE_CUE_S, f"{origin} taken over by {holder}"))
        elif holder == me and e.event in LEASE_STATES:
            self.leases[origin] = LEASE_STATES[e.event]

    def _pg_rejected(self, d: GestureDecision, reason: str, out: Output) -> None:
        self.counts["pg_rejected"] += 1
        out.append(self._feedback(d.t_ns, "text", 0.0, 0.0, f"PG rejected: {reason}"))

    # -- FSM, seed 002 §2.3 -------------------------------------------------
    def _fsm_decision(self, gesture: str, d: GestureDecision, dt: float, out: Output) -> None:
        fsm = self.fsm
        role = fsm.cfg.roles.get(gesture)
        count = self._hold(("FSM", gesture, None))
        robot = self.active.robot
        if role is not None and count == self.cfg.safety.debounce_windows:
            if fsm.onset(role):
                out.append(self._feedback(d.t_ns, "vibration", 1.0, fsm.cfg.cue_s, f"FSM {fsm.mode.label()}"))
            if role == "G12":
                closure = 1.0 if fsm.gripper_closed else 0.0
                out.append(self._cmd(robot, "FSM", "gripper", {"closure": closure}, d.t_ns))
        pose = self.poses.get(robot)
        R_TB = rpy_matrix(pose[3:6]) if pose is not None else np.eye(3)
        inc = fsm.increment(role, dt, R_TB)
        if inc is not None:
            out.append(self._cmd(robot, "FSM", "delta", {"dp": inc[0].tolist(), "drot": inc[1].tolist()}, d.t_ns))
            m = fsm.misalignment_deg[fsm.mode.motion]  # seed 002 eqs. 1-2 for this step
            self.last_command["misalignment_deg"] = round(m, 3)

    # -- seed 001 grasp -------------------------------------------------------
    def calibrated(self, report: dict) -> None:
        """A sleeve calibration report: its ``emg_levels`` set the grasp sets' channels and ranges."""
        levels = report.get("emg_levels")
        if not isinstance(levels, dict) or not levels:
            self._reject("calibration_without_levels", f"calibration {report.get('model_id', '?')}: no emg_levels")
            return
        self.emg_levels, self.emg_levels_model = levels, str(report.get("model_id", ""))
        self.grasp_sets = self._grasp_sets()
        if self.active.grasp is not None:
            self._enter_grasp()

    def _grasp_sets(self) -> dict[str, GraspConfig | str]:
        """Each grasp set's config with its channels: the set's fixed ones, else those the sleeve's
        calibration finds; or why there are none yet (no calibration, a gesture it lacks)."""
        out: dict[str, GraspConfig | str] = {}
        for name, cs in self.cfg.sets.items():
            g = cs.grasp
            if g is None or g.flexor is not None:
                if g is not None:
                    out[name] = g
                continue
            if self.emg_levels is None:
                out[name] = f"no calibration report from sleeve {self.sleeve} yet"
                continue
            try:
                found = {k: Channel(**v) for k, v in
                         grasp_channels(self.emg_levels, self.cfg.vocabulary.rest, g.flexion, g.extension).items()}
                check_channels(found["flexor"], found["extensor"])
                out[name] = msgspec.structs.replace(g, **found)
            except ValueError as e:
                out[name] = str(e)
        return out

    def _enter_grasp(self) -> None:
        g = self.grasp_sets[self.set_name]
        self.grasp = GraspController(g) if isinstance(g, GraspConfig) else None

    def _grasp_status(self) -> dict:
        if not self.grasp_sets:
            return {}
        sets = {name: {"waiting": g} if isinstance(g, str) else
                {"flexor": msgspec.structs.asdict(g.flexor), "extensor": msgspec.structs.asdict(g.extensor)}
                for name, g in self.grasp_sets.items()}
        return {"grasp": {"calibration": self.emg_levels_model, "sets": sets}}

    def _on_emg(self, b: EmgBlock, out: Output) -> None:
        if b.samples.shape[0]:
            self.now_ns = max(self.now_ns, b.t_ns + int((b.samples.shape[0] - 1) * 1e9 / b.fs))
        if self.grasp is None:
            return
        robot = self.active.robot
        for t_ns, position in self.grasp.feed(b.samples, b.fs, b.t_ns):
            if self.grasp.cfg.target == "gripper":
                out.append(self._cmd(robot, "MM", "gripper", {"closure": position}, t_ns))
            else:
                out.append(self._cmd(robot, "MM", "fingers", {"closure": [position] * 4}, t_ns))

    # -- robot events -------------------------------------------------------
    def _on_event(self, e: RobotEvent, origin: str, out: Output) -> None:
        if e.event.startswith("lease_"):
            self._on_lease(e, origin, out)
        elif e.event in ("confirmed", "pending_expired", "cancelled"):
            self.pending.pop(origin, None)
            if e.event == "pending_expired":
                out.append(self._feedback(e.t_ns, "text", 0.0, 0.0, f"{origin}: {e.detail}"))
        elif e.event == "grasp_result" and "grasp_force_n" in e.data:
            self._on_force(float(e.data["grasp_force_n"]), origin, e.t_ns, out, force_cue=True)
        elif e.event in FAILURE_EVENTS:
            out.append(self._feedback(e.t_ns, "text", 0.0, 0.0, f"{origin}: {e.event} {e.detail}".strip()))

    def _on_force(self, force: float | None, origin: str, t_ns: int, out: Output,
                  force_cue: bool = False) -> None:
        """Seed 001's haptic grasp feedback: the selected robot's grip force as vibration intensity.

        Intensity = force / force_full_scale_n in steps of 0.1; a cue goes out when the step
        changes, and is renewed every FORCE_RENEW_NS while the force lasts.
        """
        if force is None or origin != self.active.robot:
            return
        level = round(float(np.clip(force / self.cfg.feedback.force_full_scale_n, 0.0, 1.0)), 1)
        last_level, last_t = self.force_cue
        renew = level > 0.0 and t_ns - last_t >= FORCE_RENEW_NS
        if force_cue or level != last_level or renew:
            self.force_cue = (level, t_ns)
            out.append(self._feedback(t_ns, "vibration", level, FORCE_CUE_S,
                                      f"{origin}: grasp force {force:.1f} N"))

    # -- outputs ------------------------------------------------------------
    def _cmd(self, robot: str, ctype: str, name: str, args: dict, decision_t_ns: int) -> tuple:
        self.cmd_seq[robot] += 1
        seq = self.cmd_seq[robot]  # per robot, so each robot sees this source's seq increase
        # what the robot would refuse is not sent (ProtocolError: counted as bad_input)
        self.cfg.robots[robot].capabilities.check(ctype, name, args)
        cmd = RobotCommand(seq=seq, t_ns=decision_t_ns, ctype=ctype, name=name, args=args,
                           ttl_ms=self.cfg.safety.ttl_ms, source=self.iid, decision_t_ns=decision_t_ns)
        cmd.validate()
        self.counts["commands"] += 1
        self.last_cmd_ns[robot] = decision_t_ns
        self.last_command = {"robot": robot, "ctype": ctype, "name": name, "seq": seq, "t_ns": decision_t_ns}
        return (("cmd", robot), cmd)

    def _feedback(self, t_ns: int, cue: str, intensity: float, duration_s: float, text: str) -> tuple:
        self.counts["feedback"] += 1
        return (("feedback", self.sleeve), Feedback(t_ns=t_ns, cue=cue, intensity=intensity,
                                                     duration_s=duration_s, text=text))

    def _state_if_changed(self, t_ns: int, out: Output) -> None:
        key = (self.set_name, self.active.robot, self.fsm_label(), len(self.rezeros))
        if key != self._emitted_state:
            self._emitted_state = key
            out.append((("state", self.iid), self.state_message(t_ns)))


# (ctype, name) a rule sends -> how the interpreter makes its args from the operator;
# every other command is sent with the rule's fixed args (Interpreter._fixed)
SENDERS = {
    ("VJ", "drive"): Interpreter._vj,
    MM_EE: Interpreter._mm_ee,
    ("PG", "goal"): Interpreter._pg_goal,
    ("PG", "pick"): Interpreter._pg_pick,
}


def _wrap(deg: float) -> float:
    return (deg + 180.0) % 360.0 - 180.0


CONTROL_ACTIONS = {
    "engage": lambda self, d, out: self._clutch_to(True, d, out),
    "disengage": lambda self, d, out: self._clutch_to(False, d, out),
    "confirm": Interpreter._confirm,
    "cancel": Interpreter._cancel,
    "take_over": Interpreter._take_over,
}


def _state_force(m: RobotState) -> float | None:
    """Grip force a robot reports in its state: an arm's grasp_force_n, a hand's finger forces summed."""
    if "grasp_force_n" in m.extra:
        return float(m.extra["grasp_force_n"])
    if "finger_force_n" in m.extra:
        return float(sum(m.extra["finger_force_n"]))
    return None
