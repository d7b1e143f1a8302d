"""Kinematics of the delta robot (paper eqs. 6-12), frames as in paper-notes.md.

Base frame {O-XYZ}: Z up, base plane z = 0, platform below (z < 0). Arm i sits at
alpha_i = 2 (i-1) pi / 3 from X with unit vector u_i; theta_i (rad) is measured
from the base plane, positive when the arm swings down, so the elbow is
B_i = (R + la cos theta_i) u_i - la sin theta_i e_z and the platform joint is
C_i = p + r u_i, p = (x, y, z) in m the platform centre.

Position functions accept arrays of shape (..., 3) and broadcast; the
differential functions work on one pose (arrays of shape (3,)).
"""
from __future__ import annotations

import numpy as np

from .parameters import RobotParameters

ALPHA = np.array([0.0, 2.0 * np.pi / 3.0, 4.0 * np.pi / 3.0])
"""Arm angles alpha_i from X, rad."""
U = np.stack([np.cos(ALPHA), np.sin(ALPHA), np.zeros(3)], axis=1)
"""Rows: unit vectors u_i from O towards shoulder i."""
_EZ = np.array([0.0, 0.0, 1.0])


class WorkspaceError(ValueError):
    """A Cartesian point (m) is out of the robot's reach.

    Attributes ``point`` (the offending point) and ``index`` (its waypoint or
    sample index, or None) let callers report where it happened.
    """

    def __init__(self, message: str, point=None, index=None):
        super().__init__(message)
        self.point = None if point is None else tuple(float(c) for c in np.ravel(point))
        self.index = index


class SingularityError(ValueError):
    """A pose (theta in rad) is at or too close to a singularity."""


def _fmt(p) -> str:
    return "(" + ", ".join(f"{float(c):.6g}" for c in np.ravel(p)) + ") m"


def inverse_kinematics(params: RobotParameters, p) -> np.ndarray:
    """Joint angles theta (rad) of the elbow-out solution for platform position p (m).

    Eq. 7 with t = tan(theta/2), evaluated in the stable form
    t = 2 V / (-U - sqrt(U^2 - 4 K V)), exact where K = 0 (paper-notes.md).
    ``p`` has shape (..., 3); the result has the same shape.
    Raises WorkspaceError naming the first unreachable point (and its index).
    """
    p = np.asarray(p, dtype=float)
    if p.shape[-1:] != (3,):
        raise ValueError(f"a position must have 3 coordinates (x, y, z) in m, got shape {p.shape}")
    la, lb, d = params.la, params.lb, params.R - params.r
    e = p @ U.T                                   # x cos(alpha_i) + y sin(alpha_i), shape (..., 3)
    rho2 = np.sum(p * p, axis=-1, keepdims=True)
    z = p[..., 2:3]
    base = lb ** 2 - la ** 2 - rho2 - d ** 2
    K = base + 2.0 * e * (d - la) + 2.0 * d * la
    Uc = -4.0 * z * la
    V = base + 2.0 * e * (d + la) - 2.0 * d * la
    disc = Uc * Uc - 4.0 * K * V
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = -Uc - np.sqrt(disc)
        t = 2.0 * V / denom
    # denom < 0 holds for every reachable point below the base (z < 0); it fails (or is
    # NaN) for a point out of reach (disc < 0) or at or above the base plane
    bad = ~np.all(denom < 0.0, axis=-1)
    if np.any(bad):
        flat = bad.reshape(-1)
        index = int(np.argmax(flat)) if flat.size > 1 else None
        point = p.reshape(-1, 3)[index or 0]
        where = "" if index is None else f" (sample {index})"
        raise WorkspaceError(f"point {_fmt(point)}{where} is out of reach of the robot", point, index)
    return 2.0 * np.arctan(t)


def elbows(params: RobotParameters, theta) -> np.ndarray:
    """Elbow positions B_i (m), shape (..., 3, 3): rows are arms."""
    theta = np.asarray(theta, dtype=float)
    c, s = np.cos(theta), np.sin(theta)
    B = (params.R + params.la * c)[..., :, None] * U
    B[..., 2] = -params.la * s
    return B


def forward_kinematics(params: RobotParameters, theta) -> np.ndarray:
    """Platform position p (m) for joint angles theta (rad), shape (..., 3).

    Intersection of the three spheres of radius lb centred at B_i - r u_i, lower
    solution (the assembled robot hangs below its base). Raises WorkspaceError
    when the spheres do not meet.
    """
    theta = np.asarray(theta, dtype=float)
    S = elbows(params, theta) - params.r * U       # sphere centres, (..., 3, 3)
    s1, s2, s3 = S[..., 0, :], S[..., 1, :], S[..., 2, :]
    d12 = s2 - s1
    d = np.linalg.norm(d12, axis=-1, keepdims=True)
    ex = d12 / d
    d13 = s3 - s1
    i = np.sum(ex * d13, axis=-1, keepdims=True)
    ey_raw = d13 - i * ex
    j = np.linalg.norm(ey_raw, axis=-1, keepdims=True)
    ey = ey_raw / j
    ez = np.cross(ex, ey)
    x = d / 2.0
    y = (i * i + j * j) / (2.0 * j) - (i / j) * x
    h2 = params.lb ** 2 - x * x - y * y
    if np.any(~(h2 >= 0.0)):
        raise WorkspaceError(f"joint angles {np.ravel(theta)} rad do not close the chains (no assembly)")
    h = np.sqrt(h2)
    # choose the solution with the lower z
    sign = np.where(ez[..., 2:3] > 0.0, -1.0, 1.0)
    return s1 + x * ex + y * ey + sign * h * ez


def constraint_matrices(params: RobotParameters, theta, p):
    """Q (rows b_i = C_i - B_i, m) and the diagonal of B (b_i . c_i, m^2) of eq. 8 for one pose.

    Also returns b (3, 3) and c (3, 3), c_i = la (sin theta_i u_i, cos theta_i) = -dB_i/dtheta_i.
    """
    theta = np.asarray(theta, dtype=float)
    s, c_ = np.sin(theta), np.cos(theta)
    b = np.asarray(p, dtype=float) + params.r * U - elbows(params, theta)
    c = params.la * s[:, None] * U
    c[:, 2] = params.la * c_
    return b, c, np.einsum("ij,ij->i", b, c)


def jacobian(params: RobotParameters, theta, p=None) -> np.ndarray:
    """Jx (m/rad) with Xdot = Jx thetadot, Jx = -Q^-1 B (eq. 8-9; eq. 9's J is Jx^-1)."""
    if p is None:
        p = forward_kinematics(params, theta)
    b, _, bd = constraint_matrices(params, theta, p)
    return -np.linalg.solve(b, np.diag(bd))


def jacobian_inverse(params: RobotParameters, theta, p=None) -> np.ndarray:
    """J = Jx^-1 = -B^-1 Q (rad/m), thetadot = J Xdot (eq. 9)."""
    if p is None:
        p = forward_kinematics(params, theta)
    b, _, bd = constraint_matrices(params, theta, p)
    return -b / bd[:, None]


def jxdot_thetadot(params: RobotParameters, theta, thetadot, p=None) -> np.ndarray:
    """The velocity-product acceleration Jxdot thetadot (m/s^2) (eq. 10-12 as corrected).

    Jxdot thetadot = -Q^-1 (Qdot Xdot + Bdot thetadot), bdot_i = Xdot + c_i thetadot_i,
    Bdot_ii = bdot_i . c_i + b_i . cdot_i (paper-notes.md).
    """
    if p is None:
        p = forward_kinematics(params, theta)
    theta = np.asarray(theta, dtype=float)
    thetadot = np.asarray(thetadot, dtype=float)
    b, c, bd = constraint_matrices(params, theta, p)
    xdot = -np.linalg.solve(b, bd * thetadot)
    bdot = xdot + c * thetadot[:, None]
    cdot = params.la * np.cos(theta)[:, None] * U
    cdot[:, 2] = -params.la * np.sin(theta)
    cdot *= thetadot[:, None]
    bd_dot = np.einsum("ij,ij->i", bdot, c) + np.einsum("ij,ij->i", b, cdot)
    return -np.linalg.solve(b, bdot @ xdot + bd_dot * thetadot)


def cartesian_velocity(params: RobotParameters, theta, thetadot, p=None) -> np.ndarray:
    """Platform velocity Xdot = Jx thetadot (m/s)."""
    return jacobian(params, theta, p) @ np.asarray(thetadot, dtype=float)


def cartesian_acceleration(params: RobotParameters, theta, thetadot, thetaddot, p=None) -> np.ndarray:
    """Platform acceleration Xddot = Jx thetaddot + Jxdot thetadot (m/s^2)."""
    if p is None:
        p = forward_kinematics(params, theta)
    return jacobian(params, theta, p) @ np.asarray(thetaddot, float) + jxdot_thetadot(params, theta, thetadot, p)


def joint_velocity(params: RobotParameters, theta, xdot, p=None) -> np.ndarray:
    """Joint rates thetadot = Jx^-1 Xdot (rad/s) for a platform velocity (m/s)."""
    return jacobian_inverse(params, theta, p) @ np.asarray(xdot, dtype=float)


def joint_acceleration(params: RobotParameters, theta, thetadot, xddot, p=None) -> np.ndarray:
    """Joint accelerations thetaddot = Jx^-1 (Xddot - Jxdot thetadot) (rad/s^2), eq. 10."""
    if p is None:
        p = forward_kinematics(params, theta)
    rhs = np.asarray(xddot, dtype=float) - jxdot_thetadot(params, theta, thetadot, p)
    return jacobian_inverse(params, theta, p) @ rhs


def condition_number(params: RobotParameters, theta, p=None) -> float:
    """2-norm condition number of Jx (dimensionless); large near singular poses."""
    return float(np.linalg.cond(jacobian(params, theta, p)))


def check_conditioning(params: RobotParameters, theta, limit: float = 1e3, p=None) -> None:
    """Raise SingularityError when the condition number of Jx exceeds ``limit``."""
    kappa = condition_number(params, theta, p)
    if not kappa <= limit:
        raise SingularityError(
            f"pose theta={np.round(np.ravel(theta), 6).tolist()} rad is near-singular: "
            f"cond(Jx)={kappa:.3g} > {limit:.3g}"
        )


def skeleton(params: RobotParameters, theta, p) -> tuple:
    """The robot's joints for drawing it, base frame (m): (shoulders A_i = R u_i, elbows B_i (:func:`elbows`),
    platform joints C_i = p + r u_i), each of shape (3, 3), rows arms, for joint angles ``theta`` (rad) and the
    platform centre ``p`` (m). Upper arm i runs A_i-B_i (length la), its link B_i-C_i (length lb)."""
    p = np.asarray(p, dtype=float).reshape(3)
    return params.R * U, elbows(params, theta), p + params.r * U
