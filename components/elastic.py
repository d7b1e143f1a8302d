"""Elastic joints: each arm driven through a gearbox or belt that is a spring, a two-mass drive per joint.

Per joint i, with the elastic torque e_i = k_i (theta_m,i - theta_i) + c_i (omega_m,i - omega_i) (N*m):

    motor side:  J_m,i theta_m,i'' = tau_i - e_i - tau_f(omega_m,i)          (friction on the motor side)
    arm side:    the lumped model of paper eqs. 13-22 driven by e, the rotor inertia I_m moved out of it:
                 M_arm(theta) theta'' = e - G_arm - m_eq Jx^T (Jxdot omega - g_vec), M_arm = M - I_m 1

``joint_stiffness`` k (N*m/rad), ``joint_damping`` c (N*m*s/rad), ``motor_inertia`` J_m (kg*m^2: the motor's
rotor and the gear reflected to the arm's side). The state is (theta, omega, theta_m, omega_m), rad and rad/s.

Defaults, as a drive of this size would have them:

- ``motor_inertia`` 1e-2 kg*m^2: a gearbox of ratio 10-20 reflects the rotor inertia to the order of the arm's
  own inertia about its joint (5e-3 to 2e-2 kg*m^2 here); the paper's I_m (7.3e-5 kg*m^2) is a direct drive's,
  and with a motor encoder a motor that light makes the paper's PID unstable on an elastic joint.
- ``joint_stiffness`` 1150 N*m/rad: the first natural frequency f1 (:func:`components.elastic_analysis.natural_frequency`) is then 30.0 Hz
  at the star's first point, the order of a belt or a small harmonic drive (:func:`components.elastic_analysis.stiffness_for` gives
  1147 N*m/rad for 30 Hz there).
- ``joint_damping`` 0.2 N*m*s/rad: a damping ratio c / (2 sqrt(k J)) of about 2 % at f1 with the arm's
  inertia of about 0.023 kg*m^2 there, a gear's.

f1 is the lowest natural frequency of the arms with the motors held fixed (a locked rotor), from the 3x3
linearisation M_arm dd'' + (K_g + diag(k)) dd = 0 at a pose (K_g = d tau_hold / d theta):
:func:`components.elastic_analysis.natural_frequency`, with the stiffness for a frequency and one joint's loop.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .friction import JointFriction
from .parameters import ParameterError, RobotParameters
from .plant import ScalarModel

RK4_RADIUS = 2.0
"""The largest |h lambda| a substep may take (RK4's stability region reaches 2.83 along the imaginary axis and
2.79 along the negative real one)."""
MAX_SUBSTEPS = 100_000


@dataclass(frozen=True)
class ElasticDrive:
    """``joint_stiffness`` (N*m/rad), ``joint_damping`` (N*m*s/rad) and ``motor_inertia`` (kg*m^2), per joint;
    validated when built: stiffness and inertia > 0, damping >= 0, all finite."""

    joint_stiffness: tuple = (1150.0, 1150.0, 1150.0)
    joint_damping: tuple = (0.2, 0.2, 0.2)
    motor_inertia: tuple = (1e-2, 1e-2, 1e-2)

    def __post_init__(self):
        for name, positive in (("joint_stiffness", True), ("joint_damping", False), ("motor_inertia", True)):
            values = getattr(self, name)
            if len(values) != 3:
                raise ParameterError(f"{name} = {list(values)!r} must have 3 values, one per joint")
            for i, v in enumerate(values):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                        or (v <= 0 if positive else v < 0):
                    raise ParameterError(f"{name}[{i + 1}] = {v!r} must be a finite number "
                                         f"{'> 0' if positive else '>= 0'}")


def arm_mass_matrix(params: RobotParameters, theta) -> np.ndarray:
    """M_arm(theta) = M(theta) - I_m 1 (kg*m^2): the arms without the rotors."""
    from .dynamics import mass_matrix

    return mass_matrix(params, theta) - params.I_m * np.eye(3)


class ElasticModel:
    """The two-mass drives and the arms as one model: :meth:`rk4` steps the 12-float state under a torque held,
    :meth:`substeps` says how many RK4 steps a step of h takes, :meth:`energy` is the mechanical energy."""

    def __init__(self, params: RobotParameters, drive: ElasticDrive, friction: JointFriction = JointFriction()):
        self.params, self.drive, self.friction = params, drive, friction
        self.arm = ScalarModel(params, rotor=False)
        self.pose = self.arm.pose_floats

    def substeps(self, h: float, minimum: int = 1) -> int:
        """RK4 steps for a step of h s: at least ``minimum``, and enough that the drive's fastest eigenvalue,
        bounded by sqrt(k (1/J_m + 1/J_arm)) and c (1/J_m + 1/J_arm) with J_arm the arm's smallest inertia
        (I_eq - I_m), and friction's slope over J_m, stay within :data:`RK4_RADIUS`."""
        j_arm = self.params.I_eq - self.params.I_m
        worst = 0.0
        for k, c, jm in zip(self.drive.joint_stiffness, self.drive.joint_damping, self.drive.motor_inertia):
            inv = 1.0 / jm + 1.0 / j_arm
            worst = max(worst, math.sqrt(k * inv) + c * inv)
        if self.friction.active:
            worst = max(worst, self.friction.slope() / min(self.drive.motor_inertia))
        needed = h * worst / RK4_RADIUS
        if not needed <= MAX_SUBSTEPS:
            raise ParameterError(f"joint_stiffness {list(self.drive.joint_stiffness)} N*m/rad with motor_inertia "
                                 f"{list(self.drive.motor_inertia)} kg*m^2 would take {needed:.3g} RK4 steps a "
                                 f"step of {h:.6g} s, more than {MAX_SUBSTEPS}")
        return max(minimum, math.ceil(needed))

    def derivative(self, s: list, tau) -> list:
        """d/dt of the state s = (theta, omega, theta_m, omega_m) (3 each) under the motor torques tau (N*m)."""
        th, w, tm, wm = s[0:3], s[3:6], s[6:9], s[9:12]
        k, c, jm = self.drive.joint_stiffness, self.drive.joint_damping, self.drive.motor_inertia
        e = [k[i] * (tm[i] - th[i]) + c[i] * (wm[i] - w[i]) for i in range(3)]
        acc = self.arm._accel(self.pose(th[0], th[1], th[2]), w[0], w[1], w[2], e[0], e[1], e[2])
        f = self.friction.torque(wm[0], wm[1], wm[2]) if self.friction.active else (0.0, 0.0, 0.0)
        acc_m = [(tau[i] - e[i] - f[i]) / jm[i] for i in range(3)]
        return [*w, *acc, *wm, *acc_m]

    def rk4(self, s: list, tau, h: float, substeps: int) -> list:
        """The state after h s under tau held, ``substeps`` classical RK4 steps."""
        dt = h / substeps
        for _ in range(substeps):
            k1 = self.derivative(s, tau)
            k2 = self.derivative([x + 0.5 * dt * d for x, d in zip(s, k1)], tau)
            k3 = self.derivative([x + 0.5 * dt * d for x, d in zip(s, k2)], tau)
            k4 = self.derivative([x + dt * d for x, d in zip(s, k3)], tau)
            s = [x + dt / 6.0 * (a + 2.0 * (b + cc) + d) for x, a, b, cc, d in zip(s, k1, k2, k3, k4)]
        return s

    def equilibrium(self, theta0) -> list:
        """The motor angles (rad) that hold the arms still at ``theta0``: theta0 + tau_hold / k."""
        from .dynamics import holding_torque

        hold = holding_torque(self.params, theta0)
        return [float(t) + float(h) / k for t, h, k in zip(theta0, hold, self.drive.joint_stiffness)]

    def energy(self, s: list) -> float:
        """Kinetic (arms and rotors) + gravitational potential + spring energy, J."""
        from .dynamics import potential_energy

        th, w, tm, wm = (np.asarray(s[i:i + 3], float) for i in (0, 3, 6, 9))
        kinetic = 0.5 * float(w @ arm_mass_matrix(self.params, th) @ w)
        rotors = 0.5 * sum(j * v * v for j, v in zip(self.drive.motor_inertia, wm))
        spring = 0.5 * sum(k * (a - b) ** 2 for k, a, b in zip(self.drive.joint_stiffness, tm, th))
        return kinetic + float(rotors) + potential_energy(self.params, th) + float(spring)
