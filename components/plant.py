"""Time integration of the robot dynamics over one communication step.

The plant holds the torque tau (N*m) constant over [t, t + h] and advances the
state (theta in rad, omega in rad/s) with ``substeps`` steps of the classical
explicit fourth-order Runge-Kutta method (RK4). Global error is O(h^4): at
h = 0.5 ms it agrees with a tight-tolerance adaptive solution to better than
1e-9 rad over 0.5 s (tests/components/test_plant.py).

The right-hand side is evaluated by :class:`ScalarModel`, a plain-float
transcription of :func:`components.dynamics.forward_dynamics` (which stays the
reference; the tests compare the two to 1e-12). Small numpy arrays cost about
1 us per operation, and a co-simulation step runs four evaluations 20,000 times
a run: in plain floats one evaluation costs about 15 us instead of 140 us.
"""
from __future__ import annotations

import math

import numpy as np

from .dynamics import forward_dynamics
from .kinematics import U, WorkspaceError
from .parameters import RobotParameters


class ScalarModel:
    """Forward dynamics and forward kinematics of one pose in plain Python floats.

    Same model and frames as :mod:`components.dynamics` (paper eqs. 8-22 as in
    paper-notes.md).
    """

    def __init__(self, params: RobotParameters):
        self.params = params
        self._d = params.R - params.r
        self._la = params.la
        self._lb2 = params.lb ** 2
        self._ux = [float(v) for v in U[:, 0]]
        self._uy = [float(v) for v in U[:, 1]]
        self._ieq = params.I_eq
        self._meq = params.m_eq
        self._g = params.g
        self._k = params.arm_mass_moment * params.g

    def _centres(self, th):
        d, la = self._d, self._la
        out = []
        for i in range(3):
            s, c = math.sin(th[i]), math.cos(th[i])
            rad = d + la * c
            out.append((rad * self._ux[i], rad * self._uy[i], -la * s, s, c))
        return out

    def position(self, th):
        """Platform position (x, y, z) in m for theta (rad): lower three-sphere intersection."""
        try:
            return self._fk(self._centres(th))
        except ValueError:
            raise ValueError(f"joint angles theta = ({', '.join(f'{v:.6g}' for v in th)}) rad do not close "
                             f"the kinematic chains (no assembly)") from None

    def _fk(self, S):
        (x1, y1, z1, _, _), (x2, y2, z2, _, _), (x3, y3, z3, _, _) = S
        ax, ay, az = x2 - x1, y2 - y1, z2 - z1
        d = math.sqrt(ax * ax + ay * ay + az * az)
        ex = (ax / d, ay / d, az / d)
        bx, by, bz = x3 - x1, y3 - y1, z3 - z1
        i = ex[0] * bx + ex[1] * by + ex[2] * bz
        wx, wy, wz = bx - i * ex[0], by - i * ex[1], bz - i * ex[2]
        j = math.sqrt(wx * wx + wy * wy + wz * wz)
        ey = (wx / j, wy / j, wz / j)
        ez = (ex[1] * ey[2] - ex[2] * ey[1], ex[2] * ey[0] - ex[0] * ey[2], ex[0] * ey[1] - ex[1] * ey[0])
        x = d / 2.0
        y = (i * i + j * j) / (2.0 * j) - (i / j) * x
        h2 = self._lb2 - x * x - y * y
        if not h2 >= 0.0:
            raise ValueError("joint angles do not close the kinematic chains (no assembly)")
        h = math.sqrt(h2)
        if ez[2] > 0.0:
            h = -h
        return (x1 + x * ex[0] + y * ey[0] + h * ez[0],
                y1 + x * ex[1] + y * ey[1] + h * ez[1],
                z1 + x * ex[2] + y * ey[2] + h * ez[2])

    def _terms(self, th, w, p=None):
        """Kinematic terms of one pose: (S, Jx rows, Jxdot w) (eqs. 8-12 as corrected).

        Written out per arm: this runs four times per plant step.
        """
        la = self._la
        S = self._centres(th)
        px, py, pz = self._fk(S) if p is None else p
        (sx0, sy0, sz0, s0, c0), (sx1, sy1, sz1, s1, c1), (sx2, sy2, sz2, s2, c2) = S
        ux0, ux1, ux2 = self._ux
        uy0, uy1, uy2 = self._uy
        w0, w1, w2 = w
        # b_i = C_i - B_i = p - S_i; c_i = la (sin u_i, cos); bd_i = b_i . c_i
        a, bb, c = px - sx0, py - sy0, pz - sz0
        dd, e, f = px - sx1, py - sy1, pz - sz1
        g, h, k = px - sx2, py - sy2, pz - sz2
        cx0, cy0, cz0 = la * s0 * ux0, la * s0 * uy0, la * c0
        cx1, cy1, cz1 = la * s1 * ux1, la * s1 * uy1, la * c1
        cx2, cy2, cz2 = la * s2 * ux2, la * s2 * uy2, la * c2
        bd0 = a * cx0 + bb * cy0 + c * cz0
        bd1 = dd * cx1 + e * cy1 + f * cz1
        bd2 = g * cx2 + h * cy2 + k * cz2
        # Qinv = adj(Q) / det
        A, Bc, C = e * k - f * h, f * g - dd * k, dd * h - e * g
        inv = 1.0 / (a * A + bb * Bc + c * C)
        q00, q01, q02 = A * inv, (c * h - bb * k) * inv, (bb * f - c * e) * inv
        q10, q11, q12 = Bc * inv, (a * k - c * g) * inv, (c * dd - a * f) * inv
        q20, q21, q22 = C * inv, (bb * g - a * h) * inv, (a * e - bb * dd) * inv
        # Jx = -Qinv diag(bd)
        j00, j01, j02 = -q00 * bd0, -q01 * bd1, -q02 * bd2
        j10, j11, j12 = -q10 * bd0, -q11 * bd1, -q12 * bd2
        j20, j21, j22 = -q20 * bd0, -q21 * bd1, -q22 * bd2
        xd0 = j00 * w0 + j01 * w1 + j02 * w2
        xd1 = j10 * w0 + j11 * w1 + j12 * w2
        xd2 = j20 * w0 + j21 * w1 + j22 * w2
        # r_i = bdot_i . Xdot + Bdot_ii w_i, bdot_i = Xdot + c_i w_i, cdot_i = la w_i (cos u_i, -sin)
        bx0, by0, bz0 = xd0 + cx0 * w0, xd1 + cy0 * w0, xd2 + cz0 * w0
        bx1, by1, bz1 = xd0 + cx1 * w1, xd1 + cy1 * w1, xd2 + cz1 * w1
        bx2, by2, bz2 = xd0 + cx2 * w2, xd1 + cy2 * w2, xd2 + cz2 * w2
        l0, l1, l2 = la * w0, la * w1, la * w2
        r0 = (bx0 * xd0 + by0 * xd1 + bz0 * xd2
              + (bx0 * cx0 + by0 * cy0 + bz0 * cz0 + l0 * (c0 * (a * ux0 + bb * uy0) - c * s0)) * w0)
        r1 = (bx1 * xd0 + by1 * xd1 + bz1 * xd2
              + (bx1 * cx1 + by1 * cy1 + bz1 * cz1 + l1 * (c1 * (dd * ux1 + e * uy1) - f * s1)) * w1)
        r2 = (bx2 * xd0 + by2 * xd1 + bz2 * xd2
              + (bx2 * cx2 + by2 * cy2 + bz2 * cz2 + l2 * (c2 * (g * ux2 + h * uy2) - k * s2)) * w2)
        jdw = [-(q00 * r0 + q01 * r1 + q02 * r2), -(q10 * r0 + q11 * r1 + q12 * r2),
               -(q20 * r0 + q21 * r1 + q22 * r2)]
        jx = ((j00, j01, j02), (j10, j11, j12), (j20, j21, j22))
        return S, jx, jdw

    def acceleration(self, th, w, tau):
        """thetaddot (rad/s^2) for theta (rad), omega (rad/s), tau (N*m); 3-sequences of floats.

        Solves M thetaddot = tau - G_arm - m_eq Jx^T (Jxdot omega - g_vec) (paper-notes.md).
        """
        meq, ieq = self._meq, self._ieq
        S, jx, bias = self._terms(th, w)
        (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = jx
        b0, b1, b2 = bias[0], bias[1], bias[2] + self._g
        k = self._k
        r0 = tau[0] + k * S[0][4] - meq * (j00 * b0 + j10 * b1 + j20 * b2)
        r1 = tau[1] + k * S[1][4] - meq * (j01 * b0 + j11 * b1 + j21 * b2)
        r2 = tau[2] + k * S[2][4] - meq * (j02 * b0 + j12 * b1 + j22 * b2)
        m00 = ieq + meq * (j00 * j00 + j10 * j10 + j20 * j20)
        m11 = ieq + meq * (j01 * j01 + j11 * j11 + j21 * j21)
        m22 = ieq + meq * (j02 * j02 + j12 * j12 + j22 * j22)
        m01 = meq * (j00 * j01 + j10 * j11 + j20 * j21)
        m02 = meq * (j00 * j02 + j10 * j12 + j20 * j22)
        m12 = meq * (j01 * j02 + j11 * j12 + j21 * j22)
        return _solve3(((m00, m01, m02), (m01, m11, m12), (m02, m12, m22)), (r0, r1, r2))

    def inverse_kinematics(self, p):
        """theta (rad) of the elbow-out solution for p (m), eq. 7 in its stable form.

        Raises WorkspaceError (carrying the point) when p is out of reach.
        """
        x, y, z = p
        la, lb, d = self._la, self._lb2, self._d
        base = lb - la * la - (x * x + y * y + z * z) - d * d
        u = -4.0 * z * la
        theta = []
        for i in range(3):
            e = x * self._ux[i] + y * self._uy[i]
            K = base + 2.0 * e * (d - la) + 2.0 * d * la
            V = base + 2.0 * e * (d + la) - 2.0 * d * la
            disc = u * u - 4.0 * K * V
            denom = -u - math.sqrt(disc) if disc >= 0.0 else 0.0
            if not denom < 0.0:
                raise WorkspaceError(f"point ({x:.6g}, {y:.6g}, {z:.6g}) m is out of reach of the robot", p)
            theta.append(2.0 * math.atan(2.0 * V / denom))
        return theta

    def joint_motion(self, p, v, a):
        """Joint angles (rad), rates (rad/s) and accelerations (rad/s^2) of a platform motion.

        p (m), v (m/s), a (m/s^2): theta = IK(p), omega = Jx^-1 v, alpha = Jx^-1 (a - Jxdot omega)
        with Jx^-1 = -B^-1 Q (eqs. 7-10).
        """
        th = self.inverse_kinematics(p)
        S = self._centres(th)
        b = [(p[0] - S[i][0], p[1] - S[i][1], p[2] - S[i][2]) for i in range(3)]
        la = self._la
        bd = [b[i][0] * la * S[i][3] * self._ux[i] + b[i][1] * la * S[i][3] * self._uy[i] + b[i][2] * la * S[i][4]
              for i in range(3)]
        w = [-(b[i][0] * v[0] + b[i][1] * v[1] + b[i][2] * v[2]) / bd[i] for i in range(3)]
        _, _, jdw = self._terms(th, w, p)
        r = (a[0] - jdw[0], a[1] - jdw[1], a[2] - jdw[2])
        acc = [-(b[i][0] * r[0] + b[i][1] * r[1] + b[i][2] * r[2]) / bd[i] for i in range(3)]
        return th, w, acc

    def rk4_step(self, theta, omega, tau, h: float, substeps: int = 1):
        """Advance (theta rad, omega rad/s) by h seconds under constant tau (N*m) with RK4.

        Returns new (theta, omega) as lists of 3 floats.
        """
        t0, t1, t2 = (float(v) for v in theta)
        w0, w1, w2 = (float(v) for v in omega)
        tau = tuple(float(v) for v in tau)
        dt = h / substeps
        half, sixth = 0.5 * dt, dt / 6.0
        acc = self.acceleration
        for _ in range(substeps):
            a1 = acc((t0, t1, t2), (w0, w1, w2), tau)
            v2 = (w0 + half * a1[0], w1 + half * a1[1], w2 + half * a1[2])
            a2 = acc((t0 + half * w0, t1 + half * w1, t2 + half * w2), v2, tau)
            v3 = (w0 + half * a2[0], w1 + half * a2[1], w2 + half * a2[2])
            a3 = acc((t0 + half * v2[0], t1 + half * v2[1], t2 + half * v2[2]), v3, tau)
            v4 = (w0 + dt * a3[0], w1 + dt * a3[1], w2 + dt * a3[2])
            a4 = acc((t0 + dt * v3[0], t1 + dt * v3[1], t2 + dt * v3[2]), v4, tau)
            t0, t1, t2 = (t0 + sixth * (w0 + 2.0 * (v2[0] + v3[0]) + v4[0]),
                          t1 + sixth * (w1 + 2.0 * (v2[1] + v3[1]) + v4[1]),
                          t2 + sixth * (w2 + 2.0 * (v2[2] + v3[2]) + v4[2]))
            w0, w1, w2 = (w0 + sixth * (a1[0] + 2.0 * (a2[0] + a3[0]) + a4[0]),
                          w1 + sixth * (a1[1] + 2.0 * (a2[1] + a3[1]) + a4[1]),
                          w2 + sixth * (a1[2] + 2.0 * (a2[2] + a3[2]) + a4[2]))
        return [t0, t1, t2], [w0, w1, w2]


def _solve3(m, r):
    """Solve the 3x3 system m x = r by Cramer's rule (m well conditioned: M is SPD)."""
    (a, b, c), (d, e, f), (g, h, k) = m
    A, B, C = e * k - f * h, f * g - d * k, d * h - e * g
    det = a * A + b * B + c * C
    x0 = (r[0] * A + r[1] * (c * h - b * k) + r[2] * (b * f - c * e)) / det
    x1 = (r[0] * B + r[1] * (a * k - c * g) + r[2] * (c * d - a * f)) / det
    x2 = (r[0] * C + r[1] * (b * g - a * h) + r[2] * (a * e - b * d)) / det
    return [x0, x1, x2]


def state_derivative(params: RobotParameters, state, tau):
    """d/dt (theta, omega) = (omega, thetaddot) with the numpy reference model (for solve_ivp)."""
    state = np.asarray(state, dtype=float)
    return np.concatenate((state[3:], forward_dynamics(params, state[:3], state[3:], tau)))
