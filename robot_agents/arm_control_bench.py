"""`sleevelink bench arm-control`: position control against sliding-mode control.

Both controllers track the same reference joint trajectories on a Franka Panda in
PyBullet (240 Hz), nominal and with the plant changed under a model that is not: a 1 kg
payload in the hand, or every link's mass and inertia 20 % above the model's. Sliding
mode runs with its model-error estimate (the default) and without it (eq. 16 alone).
Reported per run, in simulated time (deterministic): RMS and peak joint tracking error
(rad) and the chattering measure, the mean |Δτ| between physics steps (N m).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable

import numpy as np
import pybullet as p
import pybullet_data

from runtime.json_file import json_out, write_json

from .arm_control import CONTROLLERS, DynamicModel, JointDrive, SlidingModeGains
from .arm_sim import ARM_FORCES, ARM_JOINTS, DT

URDF = "franka_panda/panda.urdf"
HOME = np.array([0.0, -0.4, 0.0, -2.2, 0.0, 1.8, 0.8])
FINGERS = (9, 10)
HAND_LINK = 8  # panda_hand, on the flange: the payload rides there
DURATION_S = 4.0

Trajectory = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


FADE_IN_S = 1.0


def _min_jerk(x: float) -> tuple[float, float, float]:
    """The minimum-jerk blend 0 -> 1 over x in [0, 1]: value and its first two derivatives in x."""
    x = min(max(x, 0.0), 1.0)
    return (10 * x**3 - 15 * x**4 + 6 * x**5, 30 * x**2 - 60 * x**3 + 30 * x**4, 60 * x - 180 * x**2 + 120 * x**3)


def sine_sweep(t: float):
    """Each joint a sine about home, amplitudes 0.4-0.5 rad, periods 2-4 s, its amplitude faded
    in from rest over FADE_IN_S with a minimum-jerk blend: a sine at full speed from t = 0 asks
    a resting arm for a velocity step, which no torque-limited joint can follow, and both
    controllers' error was then that start."""
    a = np.array([0.5, 0.4, 0.4, 0.4, 0.5, 0.4, 0.5])
    w = 2 * math.pi / np.array([4.0, 3.0, 3.5, 2.5, 2.0, 3.0, 2.0])
    f, df, ddf = _min_jerk(t / FADE_IN_S)
    df, ddf = df / FADE_IN_S, ddf / FADE_IN_S**2
    sin, cos = np.sin(w * t), np.cos(w * t)
    return (HOME + a * f * sin, a * (df * sin + f * w * cos),
            a * (ddf * sin + 2 * df * w * cos - f * w * w * sin))


def reach(t: float):
    """A minimum-jerk reach from home to a pose 0.6 rad away on every joint, in 1.5 s, and back."""
    d = np.array([0.6, 0.5, -0.6, 0.6, 0.6, -0.5, 0.6])
    period = 1.5
    u = t % (2 * period)
    sign = 1.0 if u < period else -1.0
    x = (u if u < period else u - period) / period
    pos, vel, acc = _min_jerk(x)
    vel, acc = vel / period, acc / period**2
    start = HOME if sign > 0 else HOME + d
    return start + sign * d * pos, sign * d * vel, sign * d * acc


TRAJECTORIES: dict[str, Trajectory] = {"sine": sine_sweep, "reach": reach}


def _payload(client: int, robot: int) -> None:
    mass = p.getDynamicsInfo(robot, HAND_LINK, physicsClientId=client)[0]
    p.changeDynamics(robot, HAND_LINK, mass=mass + 1.0, physicsClientId=client)


def _inertia_plus_20(client: int, robot: int) -> None:
    for link in range(p.getNumJoints(robot, physicsClientId=client)):
        info = p.getDynamicsInfo(robot, link, physicsClientId=client)
        p.changeDynamics(robot, link, mass=info[0] * 1.2, localInertiaDiagonal=[v * 1.2 for v in info[2]],
                         physicsClientId=client)


CASES: dict[str, Callable[[int, int], None] | None] = {
    "nominal": None,
    "payload_1kg": _payload,
    "inertia_+20%": _inertia_plus_20,
}


def _load(client: int) -> int:
    p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
    robot = p.loadURDF(URDF, useFixedBase=True, physicsClientId=client)
    for j, q in zip(ARM_JOINTS, HOME):
        p.resetJointState(robot, j, q, physicsClientId=client)
    return robot


def run(control: str, case: str, trajectory: str, gains: SlidingModeGains | None = None,
        duration_s: float = DURATION_S) -> dict:
    """One controller on one case and trajectory; errors and chattering in simulated time."""
    plant = p.connect(p.DIRECT)
    model_client = p.connect(p.DIRECT)
    try:
        for c in (plant, model_client):  # the model's gravity is ĝ(q)'s: both need it
            p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setTimeStep(DT, physicsClientId=plant)
        robot = _load(plant)
        model = DynamicModel(_load(model_client), model_client, ARM_JOINTS)
        if CASES[case] is not None:
            CASES[case](plant, robot)
        p.setJointMotorControlArray(robot, FINGERS, p.POSITION_CONTROL, targetPositions=[0.02, 0.02],
                                    physicsClientId=plant)
        model.rest[[7, 8]] = 0.02
        drive = JointDrive(robot, plant, ARM_JOINTS, ARM_FORCES, control, model=model, gains=gains, dt=DT)
        ref = TRAJECTORIES[trajectory]
        errors, torques = [], []
        for i in range(int(duration_s / DT)):
            q_d, qd_d, qdd_d = ref(i * DT)
            drive.apply(q_d, qd_d, qdd_d)
            p.stepSimulation(physicsClientId=plant)
            q, _ = drive.state()
            q_next, _, _ = ref((i + 1) * DT)
            errors.append(q_next - q)
            torques.append(drive.applied_torque())
        err = np.array(errors)
        tau = np.array(torques)
        return {
            "control": control, "case": case, "trajectory": trajectory,
            "rms_error_rad": float(np.sqrt(np.mean(err**2))),
            "peak_error_rad": float(np.max(np.abs(err))),
            "chattering_nm": float(np.mean(np.abs(np.diff(tau, axis=0)))),
        }
    finally:
        p.disconnect(model_client)
        p.disconnect(plant)


EQ16_ALONE = "sliding-mode eq. 16 alone"   # the same law without the model-error estimate


def compare() -> list[dict]:
    rows = []
    for trajectory in TRAJECTORIES:
        for case in CASES:
            runs = {c: run(c, case, trajectory) for c in CONTROLLERS}
            runs[EQ16_ALONE] = {**run("sliding-mode", case, trajectory, SlidingModeGains(tde=False)),
                                "control": EQ16_ALONE}
            rms = {c: r["rms_error_rad"] for c, r in runs.items()}
            rows.append({"trajectory": trajectory, "case": case, "runs": runs,
                         "rms_ratio_smc_to_position": rms["sliding-mode"] / rms["position"],
                         "rms_ratio_eq16_alone_to_position": rms[EQ16_ALONE] / rms["position"]})
    return rows


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="sleevelink bench arm-control", description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=json_out, metavar="OUT", help="write the results here")
    args = ap.parse_args(argv)
    rows = compare()
    print(f"{'trajectory':10} {'case':13} {'controller':26} {'RMS rad':>9} {'peak rad':>9} {'mean|dtau| Nm':>14}")
    for row in rows:
        for c, r in row["runs"].items():
            print(f"{row['trajectory']:10} {row['case']:13} {c:26} {r['rms_error_rad']:9.5f} "
                  f"{r['peak_error_rad']:9.5f} {r['chattering_nm']:14.4f}")
        print(f"{'':24} SMC / position RMS: {row['rms_ratio_smc_to_position']:.3f}"
              f"  (eq. 16 alone: {row['rms_ratio_eq16_alone_to_position']:.3f})")
    if args.json:
        write_json(args.json, {"dt_s": DT, "duration_s": DURATION_S, "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
