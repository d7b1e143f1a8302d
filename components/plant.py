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

from .kinematics import U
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
        return self._fk(self._centres(th))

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
        """Kinematic terms of one pose: (S, p, b, bd, Jx rows, Jxdot w) (eqs. 8-12 as corrected)."""
        la = self._la
        S = self._centres(th)
        px, py, pz = self._fk(S) if p is None else p
        b, cv, bd = [], [], []
        for i in range(3):
            sx, sy, sz, s, c = S[i]
            bi = (px - sx, py - sy, pz - sz)
            ci = (la * s * self._ux[i], la * s * self._uy[i], la * c)
            b.append(bi)
            cv.append(ci)
            bd.append(bi[0] * ci[0] + bi[1] * ci[1] + bi[2] * ci[2])
        (a, bb, c), (dd, e, f), (g, h, k) = b
        A, Bc, C = e * k - f * h, f * g - dd * k, dd * h - e * g
        det = a * A + bb * Bc + c * C
        # Qinv = adj(Q) / det, row-major
        qi = ((A / det, (c * h - bb * k) / det, (bb * f - c * e) / det),
              (Bc / det, (a * k - c * g) / det, (c * dd - a * f) / det),
              (C / det, (bb * g - a * h) / det, (a * e - bb * dd) / det))
        # Jx = -Qinv diag(bd): column j is -Qinv[:, j] * bd_j
        jx = [[-qi[r][j] * bd[j] for j in range(3)] for r in range(3)]
        xd = [jx[r][0] * w[0] + jx[r][1] * w[1] + jx[r][2] * w[2] for r in range(3)]
        rr = []
        for i in range(3):
            sx, sy, sz, s, cc = S[i]
            bdot = (xd[0] + cv[i][0] * w[i], xd[1] + cv[i][1] * w[i], xd[2] + cv[i][2] * w[i])
            cdot = (la * w[i] * cc * self._ux[i], la * w[i] * cc * self._uy[i], -la * w[i] * s)
            bdd = (bdot[0] * cv[i][0] + bdot[1] * cv[i][1] + bdot[2] * cv[i][2]
                   + b[i][0] * cdot[0] + b[i][1] * cdot[1] + b[i][2] * cdot[2])
            rr.append(bdot[0] * xd[0] + bdot[1] * xd[1] + bdot[2] * xd[2] + bdd * w[i])
        jdw = [-(qi[r][0] * rr[0] + qi[r][1] * rr[1] + qi[r][2] * rr[2]) for r in range(3)]
        return S, (px, py, pz), b, bd, jx, jdw

    def acceleration(self, th, w, tau):
        """thetaddot (rad/s^2) for theta (rad), omega (rad/s), tau (N*m); 3-sequences of floats."""
        meq = self._meq
        S, _, _, _, jx, bias = self._terms(th, w)
        bias[2] += self._g   # Jxdot thetadot - g_vec
        rhs = [tau[j] + self._k * S[j][4] - meq * (jx[0][j] * bias[0] + jx[1][j] * bias[1] + jx[2][j] * bias[2])
               for j in range(3)]
        m = [[meq * (jx[0][i] * jx[0][j] + jx[1][i] * jx[1][j] + jx[2][i] * jx[2][j]) for j in range(3)]
             for i in range(3)]
        for i in range(3):
            m[i][i] += self._ieq
        return _solve3(m, rhs)

    def inverse_kinematics(self, p):
        """theta (rad) of the elbow-out solution for p (m), eq. 7 in its stable form.

        Raises WorkspaceError (carrying the point) when p is out of reach.
        """
        from .kinematics import WorkspaceError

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
        _, _, _, _, _, jdw = self._terms(th, w, p)
        r = (a[0] - jdw[0], a[1] - jdw[1], a[2] - jdw[2])
        acc = [-(b[i][0] * r[0] + b[i][1] * r[1] + b[i][2] * r[2]) / bd[i] for i in range(3)]
        return th, w, acc

    def rk4_step(self, theta, omega, tau, h: float, substeps: int = 1):
        """Advance (theta rad, omega rad/s) by h seconds under constant tau (N*m) with RK4.

        Returns new (theta, omega) as lists of 3 floats.
        """
        th = [float(v) for v in theta]
        w = [float(v) for v in omega]
        tau = [float(v) for v in tau]
        dt = h / substeps
        acc = self.acceleration
        for _ in range(substeps):
            a1 = acc(th, w, tau)
            t2 = [th[i] + 0.5 * dt * w[i] for i in range(3)]
            w2 = [w[i] + 0.5 * dt * a1[i] for i in range(3)]
            a2 = acc(t2, w2, tau)
            t3 = [th[i] + 0.5 * dt * w2[i] for i in range(3)]
            w3 = [w[i] + 0.5 * dt * a2[i] for i in range(3)]
            a3 = acc(t3, w3, tau)
            t4 = [th[i] + dt * w3[i] for i in range(3)]
            w4 = [w[i] + dt * a3[i] for i in range(3)]
            a4 = acc(t4, w4, tau)
            th = [th[i] + dt / 6.0 * (w[i] + 2.0 * w2[i] + 2.0 * w3[i] + w4[i]) for i in range(3)]
            w = [w[i] + dt / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]) for i in range(3)]
        return th, w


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
    import numpy as np

    from .dynamics import forward_dynamics

    state = np.asarray(state, dtype=float)
    return np.concatenate((state[3:], forward_dynamics(params, state[:3], state[3:], tau)))
