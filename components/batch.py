"""Kinematics and inverse dynamics of many poses at once (vectorised over the first axis).

The same model as :mod:`components.kinematics` and :mod:`components.dynamics`
(paper eqs. 7-22 as corrected in paper-notes.md), written for arrays of N poses
so that a plan can be checked at every 0.5 ms step in milliseconds rather than
seconds (one pose through :func:`components.dynamics.inverse_dynamics` costs
about 80 us). The tests compare both, pose by pose, to 1e-12.

Shapes: theta, omega, alpha (N, 3) in rad, rad/s, rad/s^2; p, v, a (N, 3) in m,
m/s, m/s^2; torques (N, 3) in N*m.
"""
from __future__ import annotations

import numpy as np

from .kinematics import U, elbows, forward_kinematics, inverse_kinematics
from .parameters import RobotParameters


def _solve(m, rhs):
    """Solve m x = rhs for stacks m (N, 3, 3), rhs (N, 3)."""
    return np.linalg.solve(m, rhs[..., None])[..., 0]


def _terms(params: RobotParameters, theta, p):
    """b_i = C_i - B_i (N, 3, 3), c_i = -dB_i/dtheta_i (N, 3, 3) and bd_i = b_i . c_i (N, 3) (eq. 8)."""
    s, c_ = np.sin(theta), np.cos(theta)
    b = p[:, None, :] + params.r * U[None] - elbows(params, theta)
    c = params.la * s[..., None] * U[None]
    c[..., 2] = params.la * c_
    return b, c, np.einsum("nij,nij->ni", b, c)


def _jxdot_thetadot(params: RobotParameters, theta, omega, b, c, bd):
    """Jxdot thetadot (N, 3), m/s^2, as :func:`components.kinematics.jxdot_thetadot`."""
    xdot = -_solve(b, bd * omega)
    bdot = xdot[:, None, :] + c * omega[..., None]
    cdot = params.la * np.cos(theta)[..., None] * U[None]
    cdot[..., 2] = -params.la * np.sin(theta)
    cdot *= omega[..., None]
    bd_dot = np.einsum("nij,nij->ni", bdot, c) + np.einsum("nij,nij->ni", b, cdot)
    return -_solve(b, np.einsum("nij,nj->ni", bdot, xdot) + bd_dot * omega)


def joint_motion(params: RobotParameters, p, v, a):
    """Joint angles, rates and accelerations of N platform states (eqs. 7-10).

    theta = IK(p), omega = Jx^-1 v, alpha = Jx^-1 (a - Jxdot omega), Jx^-1 = -B^-1 Q;
    as :meth:`components.plant.ScalarModel.joint_motion`, pose by pose.
    """
    p, v, a = (np.asarray(x, dtype=float).reshape(-1, 3) for x in (p, v, a))
    theta = inverse_kinematics(params, p)
    b, c, bd = _terms(params, theta, p)
    omega = -np.einsum("nij,nj->ni", b, v) / bd
    rhs = a - _jxdot_thetadot(params, theta, omega, b, c, bd)
    return theta, omega, -np.einsum("nij,nj->ni", b, rhs) / bd


def inverse_dynamics(params: RobotParameters, theta, omega, alpha, p=None) -> np.ndarray:
    """tau = M alpha + C omega + G (N*m) of N joint states, as :func:`components.dynamics.inverse_dynamics`.

    I_eq alpha + G_arm + m_eq Jx^T (Xddot - g_vec), Xddot = Jx alpha + Jxdot omega,
    Jx = -Q^-1 diag(bd) (eqs. 8-22 as in paper-notes.md).
    """
    theta, omega, alpha = (np.asarray(x, dtype=float).reshape(-1, 3) for x in (theta, omega, alpha))
    p = forward_kinematics(params, theta) if p is None else np.asarray(p, float).reshape(-1, 3)
    b, c, bd = _terms(params, theta, p)
    xddot = -_solve(b, bd * alpha) + _jxdot_thetadot(params, theta, omega, b, c, bd)
    force = xddot - np.array([0.0, 0.0, -params.g])
    # Jx^T f = -diag(bd) Q^-T f
    jt_force = -bd * _solve(np.swapaxes(b, 1, 2), force)
    return (params.I_eq * alpha - params.arm_mass_moment * params.g * np.cos(theta)
            + params.m_eq * jt_force)
