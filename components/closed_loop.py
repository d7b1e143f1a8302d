"""The paper's experiment in-process: planner, PID and plant stepped without FMI.

Same algorithm as the co-simulation master (Gauss-Seidel, fixed step h): at
t_k = t0 + k h the references and plant outputs are sampled, the PID gives tau_k
from them (direct feedthrough), the plant integrates [t_k, t_k + h] with tau_k
held. Used as the reference the co-simulation is tested against and by the
benchmark that measures the cost of FMI.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .dynamics import holding_torque, inverse_dynamics
from .kinematics import inverse_kinematics
from .parameters import ParameterError, RobotParameters
from .pid import PIDGains, PIDState, pid_step
from .plant import ScalarModel

FEEDFORWARD = ("none", "hold", "gravity", "inverse_dynamics")


class ReferenceSample(NamedTuple):
    """Joint references (rad, rad/s, rad/s^2), Cartesian reference (m) and feedforward (N*m).

    A named tuple, not a frozen dataclass: the planner FMU makes one every step.
    """

    theta: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    position: np.ndarray
    tau_ff: np.ndarray


class Reference:
    """Joint references at any time t (s) from a Cartesian plan, in one of two modes.

    ``mode="cartesian"``: IK of the Cartesian LSPB plan at t (the paper's baseline),
    rates through the Jacobian (eqs. 9-10). ``mode="combined"``: the quintic
    joint-space spline (eqs. 28-33); the reported position is FK of its angles.
    ``feedforward``: "none"; "hold" (holding torque of the first point, constant);
    "gravity" (G(theta_ref)); "inverse_dynamics" (tau(theta_ref, omega_ref, alpha_ref)).
    """

    def __init__(self, params: RobotParameters, cartesian_plan, joint_plan=None, mode: str = "combined",
                 feedforward: str = "hold"):
        if mode not in ("cartesian", "combined"):
            raise ParameterError(f"mode={mode!r} must be 'cartesian' or 'combined'")
        if feedforward not in FEEDFORWARD:
            raise ParameterError(f"feedforward={feedforward!r} must be one of {list(FEEDFORWARD)}")
        if mode == "combined" and joint_plan is None:
            raise ParameterError("mode='combined' needs a joint plan")
        self.params, self.cartesian, self.joint = params, cartesian_plan, joint_plan
        self.mode, self.feedforward = mode, feedforward
        self._model = ScalarModel(params)
        theta0 = inverse_kinematics(params, cartesian_plan.waypoints[0])
        self._hold = holding_torque(params, theta0).tolist()

    def __call__(self, t: float) -> ReferenceSample:
        """The references at t (s), as arrays of shape (3,)."""
        return ReferenceSample(*(np.array(values, dtype=float) for values in self.lists(t)))

    def lists(self, t: float) -> tuple:
        """The same references as plain lists of floats (theta, omega, alpha, position, tau_ff): what
        the planner FMU publishes every step, without building arrays only to take them apart."""
        params = self.params
        if self.mode == "combined":
            theta, omega, alpha = (q.tolist() for q in self.joint.evaluate(t)[:3])
            p = list(self._model.position(theta))
        else:
            p, v, a = self.cartesian.evaluate(t)
            theta, omega, alpha = self._model.joint_motion(p, v, a)
            p = p.tolist()
        if self.feedforward == "hold":
            ff = self._hold
        elif self.feedforward == "gravity":
            ff = holding_torque(params, theta, p).tolist()
        elif self.feedforward == "inverse_dynamics":
            ff = inverse_dynamics(params, theta, omega, alpha, p).tolist()
        else:
            ff = [0.0, 0.0, 0.0]
        return theta, omega, alpha, p, list(ff)


def simulate(params: RobotParameters, reference: Reference, gains: PIDGains, stop_time: float,
             t0: float = 0.0, substeps: int = 1, delayed: bool = False) -> dict:
    """Run the closed loop from rest at the reference's start, step h = gains.sample_time.

    ``delayed``: the plant integrates [t_k, t_k + h] with the torque of the previous sample,
    the one sample of computational delay that a Jacobi master gives (README, the
    controller's rule), and its first step with the first sample's torque (which such a
    master reads from the controller during initialisation); otherwise with tau_k
    (Gauss-Seidel).
    Returns arrays keyed ``time`` (s), ``theta_ref``, ``theta`` (rad), ``omega`` (rad/s),
    ``tau`` (N*m, the controller's output), with n + 1 rows for n = round((stop_time - t0) / h) steps.
    """
    h = gains.sample_time
    n = int(round((stop_time - t0) / h))
    model = ScalarModel(params)
    theta = list(reference(t0).theta)
    omega = [0.0, 0.0, 0.0]
    state = PIDState()
    applied = None
    out = {k: np.empty((n + 1, 3)) for k in ("theta_ref", "theta", "omega", "tau")}
    out["time"] = t0 + h * np.arange(n + 1)
    for k in range(n + 1):
        theta_ref, _, _, _, tau_ff = reference.lists(t0 + k * h)
        error = [theta_ref[j] - theta[j] for j in range(3)]
        tau, next_state = pid_step(gains, state, error, tau_ff)
        out["theta_ref"][k], out["theta"][k], out["omega"][k], out["tau"][k] = theta_ref, theta, omega, tau
        if k < n:
            state = next_state
            theta, omega = model.rk4_step(theta, omega, (applied or tau) if delayed else tau, h, substeps)
            applied = tau
    return out
