"""Arm joint controllers: PyBullet's position motors, or sliding-mode control in torque mode.

Both follow a desired joint trajectory (q_d, q̇_d, q̈_d) one physics step at a time.

Sliding-mode control follows seed 001 (eqs. 13-19), with the robot's dynamic model
M(q)q̈ + C(q, q̇)q̇ + g(q) = τ (eq. 12, the Euler-Lagrange model of eqs. 10-11) taken from
PyBullet itself: ``calculateMassMatrix`` gives M̂(q) and ``calculateInverseDynamics`` at
zero acceleration gives Ĉ(q, q̇)q̇ + ĝ(q). The model may live in another physics client
(a nominal robot beside a plant carrying a payload), which is how the bench measures
model mismatch.

- e = q_d - q                                   (eq. 13)
- q̇_r = q̇_d + μ e,  q̈_r = q̈_d + μ ė
- s = ė + μ e                                   (eq. 15)
- τ = M̂ (q̈_r + K s + k sat(s / φ)) + Ĉ q̇ + ĝ   (eq. 16)

Three departures from the paper, all standard: eq. 16's linear and switching terms act in
acceleration units through M̂, so one gain suits joints whose inertia differs a
hundred-fold (the Panda's wrist against its shoulder; with torque-unit gains either the
wrist goes unstable at 240 Hz or the shoulder barely moves); Ĉ(q, q̇)q̇_r is taken as Ĉ(q, q̇)q̇ (the
difference, Ĉ(q, q̇)s, is a term the robust part dominates, as eq. 19's bound does for the
other model errors), and sgn(s) is replaced by the saturation sat(s/φ) in a boundary layer
of width φ, which stops the torque chattering a pure sign function causes between physics
steps (Slotine & Li, Applied Nonlinear Control, sec. 7.3). ``boundary=0`` restores sgn(s).

One addition, also standard: time-delay estimation of what the model misses (Youcef-Toumi
& Ito 1990; Hsia & Gao 1990). The last step's torque τ⁻ should have given the acceleration
M̂⁻¹(τ⁻ - Ĉq̇⁻ - ĝ⁻); the joints' velocity change says what it did give, q̈⁻ = (q̇ - q̇⁻)/Δt,
and the difference δ̂ = q̈⁻ - M̂⁻¹(τ⁻ - Ĉq̇⁻ - ĝ⁻) is the payload, the inertia error and the
friction the model lacks, in acceleration units. The law subtracts it:
τ = M̂ (q̈_r + K s + k sat(s / φ) - δ̂) + Ĉ q̇ + ĝ. The robust term then has only the
change of δ̂ over one step left to dominate, where without it a 1 kg payload in the hand
is more than k sat(s/φ) can hold inside the boundary layer. ``tde=False`` is eq. 16 alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p


class DynamicModel:
    """M̂(q) and Ĉ(q, q̇)q̇ + ĝ(q) of a PyBullet body (seed 001 eq. 12).

    ``joints`` are the controlled joints; every other movable joint is held at ``rest``
    (PyBullet's dynamics calls want a value for each degree of freedom)."""

    def __init__(self, body: int, client: int, joints: tuple[int, ...]):
        self.body, self.client = body, client
        movable = [j for j in range(p.getNumJoints(body, physicsClientId=client))
                   if p.getJointInfo(body, j, physicsClientId=client)[2] != p.JOINT_FIXED]
        self.n_dof = len(movable)
        self.index = np.array([movable.index(j) for j in joints])
        self.rest = np.zeros(self.n_dof)

    def _full(self, x: np.ndarray, fill: np.ndarray) -> list[float]:
        out = fill.copy()
        out[self.index] = x
        return list(out)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        m = np.array(p.calculateMassMatrix(self.body, self._full(q, self.rest), physicsClientId=self.client))
        return m[np.ix_(self.index, self.index)]

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Ĉ(q, q̇)q̇ + ĝ(q): inverse dynamics at zero acceleration."""
        zero = np.zeros(self.n_dof)
        tau = p.calculateInverseDynamics(self.body, self._full(q, self.rest), self._full(qd, zero),
                                         list(zero), physicsClientId=self.client)
        return np.array(tau)[self.index]


@dataclass
class SlidingModeGains:
    mu: float = 40.0  # 1/s: the sliding surface's slope (eq. 15)
    k_s: float = 80.0  # 1/s: the linear term on s (eq. 16's "+ s", given a gain)
    k: float = 20.0  # rad/s^2: the switching gain (eq. 16's k)
    boundary: float = 0.1  # rad/s: boundary-layer width φ; 0 is the paper's sgn(s)
    tde: bool = True  # subtract the time-delay estimate δ̂ of the model error (above)


class SlidingModeControl:
    """Seed 001 eq. 16 with a boundary layer. Pure: state in, torque out."""

    name = "sliding-mode"

    def __init__(self, model: DynamicModel, gains: SlidingModeGains | None = None,
                 torque_limit: np.ndarray | None = None, dt: float = 1.0 / 240.0):
        self.model = model
        self.gains = gains or SlidingModeGains()
        self.torque_limit = torque_limit
        self.dt = dt
        self.model_error = None  # δ̂, rad/s^2 per joint, once a step has been taken
        self._last = None        # (q̇, M̂, Ĉq̇ + ĝ, τ) of the last step

    def switching(self, s: np.ndarray) -> np.ndarray:
        phi = self.gains.boundary
        return np.sign(s) if phi <= 0 else np.clip(s / phi, -1.0, 1.0)

    def estimate(self, qd: np.ndarray) -> np.ndarray:
        """δ̂: the acceleration the last step's torque gave beyond what the model predicted."""
        qd0, m0, bias0, tau0 = self._last
        self.model_error = (qd - qd0) / self.dt - np.linalg.solve(m0, tau0 - bias0)
        return self.model_error

    def torque(self, q, qd, q_d, qd_d, qdd_d) -> np.ndarray:
        g = self.gains
        e = np.asarray(q_d) - q  # eq. 13
        e_dot = np.asarray(qd_d) - qd
        s = e_dot + g.mu * e  # eq. 15
        qdd_r = np.asarray(qdd_d) + g.mu * e_dot
        acc = qdd_r + g.k_s * s + g.k * self.switching(s)
        if g.tde and self._last is not None:
            acc = acc - self.estimate(qd)
        m, bias = self.model.mass_matrix(q), self.model.bias(q, qd)
        tau = m @ acc + bias  # eq. 16
        if self.torque_limit is not None:
            tau = np.clip(tau, -self.torque_limit, self.torque_limit)
        self._last = (np.array(qd, float), m, bias, tau)
        return tau


class JointDrive:
    """Drives ``joints`` of a PyBullet body with one of the controllers in CONTROLLERS."""

    def __init__(self, body: int, client: int, joints: tuple[int, ...], forces, control: str,
                 model: DynamicModel | None = None, gains: SlidingModeGains | None = None,
                 dt: float = 1.0 / 240.0):
        if control not in CONTROLLERS:
            raise ValueError(f"arm control: {control!r} is not one of {sorted(CONTROLLERS)}")
        self.body, self.client, self.joints = body, client, tuple(joints)
        self.forces = np.asarray(forces, float)
        self.control = control
        self.smc = None
        if control == "sliding-mode":
            self.smc = SlidingModeControl(model or DynamicModel(body, client, self.joints), gains, self.forces, dt)
            # torque mode: PyBullet's default velocity motors must let go first
            p.setJointMotorControlArray(body, self.joints, p.VELOCITY_CONTROL, forces=[0.0] * len(self.joints),
                                        physicsClientId=client)
        self.last_torque = np.zeros(len(self.joints))

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        s = p.getJointStates(self.body, self.joints, physicsClientId=self.client)
        return np.array([x[0] for x in s]), np.array([x[1] for x in s])

    def apply(self, q_d, qd_d, qdd_d) -> None:
        CONTROLLERS[self.control](self, q_d, qd_d, qdd_d)

    def _position(self, q_d, qd_d, _qdd_d) -> None:
        p.setJointMotorControlArray(self.body, self.joints, p.POSITION_CONTROL, targetPositions=list(q_d),
                                    targetVelocities=list(qd_d), forces=list(self.forces),
                                    physicsClientId=self.client)

    def _sliding_mode(self, q_d, qd_d, qdd_d) -> None:
        q, qd = self.state()
        self.last_torque = self.smc.torque(q, qd, q_d, qd_d, qdd_d)
        p.setJointMotorControlArray(self.body, self.joints, p.TORQUE_CONTROL, forces=list(self.last_torque),
                                    physicsClientId=self.client)

    def applied_torque(self) -> np.ndarray:
        """The torque the joints got on the last step (PyBullet's own figure for its motors)."""
        if self.smc is not None:
            return self.last_torque.copy()
        s = p.getJointStates(self.body, self.joints, physicsClientId=self.client)
        return np.array([x[3] for x in s])


CONTROLLERS = {
    "position": JointDrive._position,
    "sliding-mode": JointDrive._sliding_mode,
}
