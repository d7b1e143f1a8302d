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

Multi-rate: a PID at step h_c on a plant that holds its torque for h_p = r h_c
(r whole) sees the plant's output change once per plant step, so between two plant
steps its error is constant: its integral adds e h_c r times, its derivative
(e_k - e_(k-1))/h_c acts once and is then zero, and the plant takes the torque of
the sample at its own step start. Per plant step that is the PID
    C_eff(z) = Kp + Ki (h_p z^-1 / (1 - z^-1) + h_c) + Kd (1 - z^-1) / h_c
at h_p: the derivative gain is r times the single-rate one at h_p (r = 1 gives C(z)).
A PID slower than its plant is the single-rate loop at the PID's step.

The per-joint loops neglect the coupling through M. :func:`coupled_pole_radius` keeps
it: the full linearised plant M(theta0) dtheta'' + K dtheta = dtau (K = dG/dtheta, 3x3),
held over each plant step (exact ZOH), under the three joint PIDs; its largest
closed-loop |pole| (z-plane) is below 1 exactly when the sampled coupled loop is
stable. M's smallest eigenvalue is about half its diagonal here, so the coupled loop
has about half the per-joint gain margin.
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
    loop_step_s: float                #: the sampled loop's step: the slower of the PID's and the plant's, s
    delayed_gain_margin: float        #: sampled loop with one more sample of delay, absolute
    delayed_phase_margin_deg: float   #: sampled loop with one more sample of delay, deg


def linearise(params: RobotParameters, theta0, dtheta: float = 1e-6):
    """Per-joint inertia J_i = M_ii (kg*m^2) and gravity stiffness k_i (N*m/rad) at theta0 (rad)."""
    mass, stiffness = linearise_coupled(params, theta0, dtheta)
    return np.diag(mass).copy(), np.diag(stiffness).copy()


def pid_transfer_functions(kp: float, ki: float, kd: float, h: float, plant_step: float = None):
    """Continuous C(s), and the discrete PID at step h (s) as the plant sees it: C(z) at the slower of h and
    ``plant_step`` (s, default h), with the multi-rate C_eff(z) when the plant is r times slower."""
    import control as ct

    s = ct.tf("s")
    h_p = h if plant_step is None else plant_step
    step = max(h, h_p)
    zi = ct.tf([1.0], [1.0, 0.0], step)          # z^-1
    one = ct.tf([1.0], [1.0], step)
    if h_p > h:
        c_z = kp + ki * (h_p * zi / (one - zi) + h) + kd * (one - zi) / h
    else:
        c_z = kp + ki * step * one / (one - zi) + kd * (one - zi) / step
    return kp + ki / s + kd * s, ct.minreal(c_z, verbose=False)


def joint_loop(inertia: float, stiffness: float, kp: float, ki: float, kd: float, h: float,
               joint: int = 1, plant_step: float = None) -> JointLoop:
    """Closed-loop poles and margins of one joint, continuous and sampled (PID at h s, plant at
    ``plant_step`` s, default h)."""
    import control as ct

    plant = ct.tf([1.0], [inertia, 0.0, stiffness])
    c_s, c_z = pid_transfer_functions(kp, ki, kd, h, plant_step)
    h = c_z.dt
    loop = c_s * plant
    _, pm, _, wc = ct.margin(loop)
    gm = continuous_gain_margin(loop, inertia, stiffness)
    closed = ct.feedback(loop, 1)
    loop_z = c_z * ct.sample_system(plant, h, method="zoh")
    gm_z, pm_z, _, wc_z = ct.margin(loop_z)
    gm_d, pm_d, _, _ = ct.margin(loop_z * ct.tf([1.0], [1.0, 0.0], h))
    return JointLoop(joint, float(inertia), float(stiffness), np.asarray(closed.poles()),
                     gm, float(pm), float(wc), float(ct.bandwidth(closed)),
                     np.asarray(ct.feedback(loop_z, 1).poles()), float(gm_z), float(pm_z), float(wc_z), float(h),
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


def linearise_coupled(params: RobotParameters, theta0, dtheta: float = 1e-6):
    """M(theta0) (kg*m^2) and the gravity stiffness K = dG/dtheta (N*m/rad), both 3x3, at theta0 (rad)."""
    theta0 = np.asarray(theta0, dtype=float)
    stiffness = np.empty((3, 3))
    for i in range(3):
        step = np.zeros(3)
        step[i] = dtheta
        stiffness[:, i] = (holding_torque(params, theta0 + step) - holding_torque(params, theta0 - step)) / (2 * dtheta)
    return mass_matrix(params, theta0), stiffness


def coupled_pole_radius(params: RobotParameters, gains: PIDGains, theta0, plant_step: float = None,
                        delayed: bool = False) -> float:
    """Largest |closed-loop pole| of the coupled sampled loop about theta0 (rad): the 3x3 linearised plant
    held over each plant step (``plant_step`` s, default the PID's), the joint PIDs (multi-rate C_eff where
    the plant is slower), and ``delayed``: one more sample of delay (a Jacobi master). < 1: stable."""
    import control as ct

    inertia, stiffness = linearise_coupled(params, theta0)
    a = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.linalg.solve(inertia, stiffness), np.zeros((3, 3))]])
    b = np.vstack([np.zeros((3, 3)), np.linalg.inv(inertia)])
    plant = ct.ss(a, b, np.hstack([np.eye(3), np.zeros((3, 3))]), 0)
    pids = [pid_transfer_functions(gains.Kp[j], gains.Ki[j], gains.Kd[j], gains.sample_time, plant_step)[1]
            for j in range(3)]
    step = pids[0].dt
    controller = ct.append(*[ct.ss(c * ct.tf([1.0], [1.0, 0.0], step) if delayed else c) for c in pids])
    closed = ct.feedback(ct.c2d(plant, step, "zoh") * controller, np.eye(3))
    return float(np.max(np.abs(closed.poles())))


def analyse_pid(params: RobotParameters, gains: PIDGains, theta0, plant_step: float = None) -> list:
    """The three joint loops (:class:`JointLoop`) of ``gains`` about the pose theta0 (rad), with the plant
    stepped every ``plant_step`` s (default: the PID's sample time)."""
    inertia, stiffness = linearise(params, theta0)
    return [joint_loop(inertia[i], stiffness[i], gains.Kp[i], gains.Ki[i], gains.Kd[i],
                       gains.sample_time, i + 1, plant_step) for i in range(3)]
