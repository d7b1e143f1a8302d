"""Loop analysis of the joint PID with python-control.

The plant is linearised about a pose theta0 (rad), per joint, neglecting the
coupling terms of M: J_i dthetaddot + k_i dtheta = dtau with J_i = M_ii(theta0)
(kg*m^2) and the gravity stiffness k_i = dG_i/dtheta_i (N*m/rad), so
P_i(s) = 1 / (J_i s^2 + k_i). The continuous PID is C(s) = Kp + Ki/s + Kd s; the
sampled loop uses the exact zero-order-hold discretisation of P_i at step h and
the discrete PID of :mod:`components.pid`, C(z) = Kp + Ki h z/(z-1) + Kd (z-1)/(h z),
so it contains the sample-and-hold delay. The delayed loop z^-1 C(z) P(z) adds the one
sample of computational delay that a Jacobi master gives (the controller's rule in the
README): on the unit circle |z^-1| = 1, so it keeps the crossover and takes w h of phase.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .dynamics import holding_torque, mass_matrix
from .parameters import RobotParameters
from .pid import PIDGains


@dataclass(frozen=True)
class JointLoop:
    """Linear loop data of one joint; margins as python-control gives them (inf where none)."""

    joint: int                    #: 1..3
    inertia: float                #: J_i, kg*m^2
    stiffness: float              #: k_i, N*m/rad
    poles: np.ndarray             #: closed-loop poles, continuous (1/s)
    gain_margin: float            #: continuous, absolute (inf: the phase never crosses -180 deg)
    phase_margin_deg: float       #: continuous, deg
    crossover_rad_s: float        #: gain crossover, rad/s
    bandwidth_rad_s: float        #: closed-loop -3 dB bandwidth, rad/s
    sampled_poles: np.ndarray     #: closed-loop poles of the sampled loop (z-plane)
    sampled_gain_margin: float    #: sampled loop, absolute (not dB)
    sampled_phase_margin_deg: float
    sampled_crossover_rad_s: float    #: gain crossover of the sampled loop, rad/s
    delayed_gain_margin: float        #: sampled loop with one more sample of delay, absolute
    delayed_phase_margin_deg: float   #: sampled loop with one more sample of delay, deg


def linearise(params: RobotParameters, theta0, dtheta: float = 1e-6):
    """Per-joint inertia J_i = M_ii (kg*m^2) and gravity stiffness k_i (N*m/rad) at theta0 (rad)."""
    theta0 = np.asarray(theta0, dtype=float)
    inertia = np.diag(mass_matrix(params, theta0)).copy()
    stiffness = np.empty(3)
    for i in range(3):
        step = np.zeros(3)
        step[i] = dtheta
        stiffness[i] = (holding_torque(params, theta0 + step)[i]
                        - holding_torque(params, theta0 - step)[i]) / (2.0 * dtheta)
    return inertia, stiffness


def pid_transfer_functions(kp: float, ki: float, kd: float, h: float):
    """Continuous C(s) and discrete C(z) (step h s) of one joint's PID."""
    import control as ct

    s = ct.tf("s")
    z = ct.tf([1.0, 0.0], [1.0], h)
    return kp + ki / s + kd * s, kp + ki * h * z / (z - 1) + kd * (z - 1) / (h * z)


def joint_loop(inertia: float, stiffness: float, kp: float, ki: float, kd: float, h: float,
               joint: int = 1) -> JointLoop:
    """Closed-loop poles and margins of one joint, continuous and sampled."""
    import control as ct

    plant = ct.tf([1.0], [inertia, 0.0, stiffness])
    c_s, c_z = pid_transfer_functions(kp, ki, kd, h)
    loop = c_s * plant
    _, pm, _, wc = ct.margin(loop)
    gm = continuous_gain_margin(loop, inertia, stiffness)
    closed = ct.feedback(loop, 1)
    loop_z = c_z * ct.sample_system(plant, h, method="zoh")
    gm_z, pm_z, _, wc_z = ct.margin(loop_z)
    gm_d, pm_d, _, _ = ct.margin(loop_z * ct.tf([1.0], [1.0, 0.0], h))
    return JointLoop(joint, float(inertia), float(stiffness), np.asarray(closed.poles()),
                     gm, float(pm), float(wc), float(ct.bandwidth(closed)),
                     np.asarray(ct.feedback(loop_z, 1).poles()), float(gm_z), float(pm_z), float(wc_z),
                     float(gm_d), float(pm_d))


def continuous_gain_margin(loop, inertia: float, stiffness: float) -> float:
    """Smallest gain margin of the continuous loop, not counting the undamped resonance.

    P = 1/(J s^2 + k) has an undamped pole pair at sqrt(k/J) where the phase jumps
    by 180 deg with |L| infinite; python-control reports a (meaningless) gain margin
    of about 0 there. Only true phase crossovers count; inf when there is none.
    """
    import control as ct

    gms, _, _, wpc, _, _ = ct.stability_margins(loop, returnall=True)
    resonance = np.sqrt(stiffness / inertia) if stiffness > 0 else None
    real = [float(g) for g, w in zip(np.atleast_1d(gms), np.atleast_1d(wpc))
            if resonance is None or abs(w - resonance) > 1e-3 * resonance]
    return min(real) if real else float("inf")


def analyse_pid(params: RobotParameters, gains: PIDGains, theta0) -> list:
    """The three joint loops (:class:`JointLoop`) of ``gains`` about the pose theta0 (rad)."""
    inertia, stiffness = linearise(params, theta0)
    return [joint_loop(inertia[i], stiffness[i], gains.Kp[i], gains.Ki[i], gains.Kd[i],
                       gains.sample_time, i + 1) for i in range(3)]
