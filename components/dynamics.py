"""Lumped rigid-body dynamics of the delta robot (paper eqs. 13-22, as in paper-notes.md).

Equation of motion (virtual work, energy-consistent):
    I_eq thetaddot + m_eq Jx^T (Xddot - g_vec) + G_arm(theta) = tau,
with Xddot = Jx thetaddot + Jxdot thetadot, g_vec = (0, 0, -g) m/s^2 and
G_arm_i = -(m_b/2 + 2 m_l/3 + m_c) g la cos theta_i (N*m). In the form of eq. 13:
    M(theta) thetaddot + C(theta, thetadot) thetadot + G(theta) = tau,
M = I_eq I + m_eq Jx^T Jx (eq. 22, the printed J is Jx), C thetadot = m_eq Jx^T Jxdot thetadot,
G = G_arm - m_eq Jx^T g_vec. theta in rad, thetadot in rad/s, tau in N*m.

The 2/3 above is the paper's lumping of a passive link (2/3 at the elbow, 1/3 at
the platform). With RobotParameters(passive_link_split="uniform_rod") every
function here uses 1/2 at the elbow and m_eq = m_p + 3 m_l/2 + payload instead,
through params.I_eq, params.m_eq and params.arm_mass_moment.
"""
from __future__ import annotations

import numpy as np

from .kinematics import forward_kinematics, jacobian, jxdot_thetadot
from .parameters import RobotParameters


def _pose(params, theta, p):
    theta = np.asarray(theta, dtype=float)
    if p is None:
        p = forward_kinematics(params, theta)
    return theta, p, jacobian(params, theta, p)


def gravity_vector(params: RobotParameters) -> np.ndarray:
    """g_vec = (0, 0, -g), m/s^2."""
    return np.array([0.0, 0.0, -params.g])


def mass_matrix(params: RobotParameters, theta, p=None) -> np.ndarray:
    """M(theta) = I_eq I + m_eq Jx^T Jx, kg*m^2 (eq. 22)."""
    _, _, jx = _pose(params, theta, p)
    return params.I_eq * np.eye(3) + params.m_eq * jx.T @ jx


def coriolis_term(params: RobotParameters, theta, thetadot, p=None) -> np.ndarray:
    """C(theta, thetadot) thetadot = m_eq Jx^T Jxdot thetadot, N*m (eq. 13)."""
    theta, p, jx = _pose(params, theta, p)
    return params.m_eq * jx.T @ jxdot_thetadot(params, theta, thetadot, p)


def arm_gravity(params: RobotParameters, theta) -> np.ndarray:
    """G_arm_i = -arm_mass_moment g cos theta_i = -(m_b/2 + 2 m_l/3 + m_c) g la cos theta_i, N*m ("paper")."""
    return -params.arm_mass_moment * params.g * np.cos(np.asarray(theta, dtype=float))


def gravity_term(params: RobotParameters, theta, p=None) -> np.ndarray:
    """G(theta) = G_arm - m_eq Jx^T g_vec, N*m (eq. 13)."""
    theta, p, jx = _pose(params, theta, p)
    return arm_gravity(params, theta) - params.m_eq * jx.T @ gravity_vector(params)


def holding_torque(params: RobotParameters, theta, p=None) -> np.ndarray:
    """Torque (N*m) that keeps the robot at rest at theta: tau_hold = G(theta)."""
    return gravity_term(params, theta, p)


def inverse_dynamics(params: RobotParameters, theta, thetadot, thetaddot, p=None) -> np.ndarray:
    """tau = M thetaddot + C thetadot + G, N*m (eq. 13)."""
    theta, p, jx = _pose(params, theta, p)
    xddot = jx @ np.asarray(thetaddot, float) + jxdot_thetadot(params, theta, thetadot, p)
    return (params.I_eq * np.asarray(thetaddot, float) + arm_gravity(params, theta)
            + params.m_eq * jx.T @ (xddot - gravity_vector(params)))


def forward_dynamics(params: RobotParameters, theta, thetadot, tau, p=None) -> np.ndarray:
    """thetaddot (rad/s^2) from M thetaddot = tau - G_arm - m_eq Jx^T (Jxdot thetadot - g_vec)."""
    theta, p, jx = _pose(params, theta, p)
    bias = jxdot_thetadot(params, theta, thetadot, p) - gravity_vector(params)
    rhs = np.asarray(tau, dtype=float) - arm_gravity(params, theta) - params.m_eq * jx.T @ bias
    M = params.I_eq * np.eye(3) + params.m_eq * jx.T @ jx
    return np.linalg.solve(M, rhs)


def kinetic_energy(params: RobotParameters, theta, thetadot, p=None) -> float:
    """T = 1/2 thetadot^T M thetadot, J."""
    w = np.asarray(thetadot, dtype=float)
    return 0.5 * float(w @ mass_matrix(params, theta, p) @ w)


def potential_energy(params: RobotParameters, theta, p=None) -> float:
    """V = g [m_eq z - arm_mass_moment sum_i sin theta_i], J (zero at the base plane).

    arm_mass_moment = (m_b/2 + 2 m_l/3 + m_c) la for the paper's split.
    """
    theta = np.asarray(theta, dtype=float)
    if p is None:
        p = forward_kinematics(params, theta)
    return params.g * (params.m_eq * float(p[2]) - params.arm_mass_moment * float(np.sum(np.sin(theta))))


def total_energy(params: RobotParameters, theta, thetadot, p=None) -> float:
    """T + V, J; conserved with tau = 0 (no friction in the model)."""
    theta = np.asarray(theta, dtype=float)
    if p is None:
        p = forward_kinematics(params, theta)
    return kinetic_energy(params, theta, thetadot, p) + potential_energy(params, theta, p)
