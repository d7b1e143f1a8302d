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

The right-hand side runs as closures made once per model (:func:`_compile`): the pose of an angle
triple (the arms' elbow centres, their sines and cosines, the platform position, which
:meth:`ScalarModel.pose` calls), the acceleration at a pose (:meth:`ScalarModel.acceleration`), and
RK4 with both written out in each stage (:meth:`ScalarModel.rk4_step`). They are the floating-point
operations of ``_centres``, ``_fk`` and ``_terms`` and of the mass-matrix solve, in the same order,
spelled out with local names (no calls, tuples of tuples or attribute look-ups inside): RK4 costs
about 3/4 of what the method-by-method version did, for the same floats. A caller that already knows the pose of the step's start (the plant FMU
computes it for its position outputs) passes it, and the step computes one pose fewer.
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

    def __init__(self, params: RobotParameters, rotor: bool = True):
        """``rotor=False``: the arms without the motors' rotor inertia I_m (an elastic drive's arm side, whose
        rotors are a mass of their own: components.elastic)."""
        self.params = params
        self._d = params.R - params.r
        self._la = params.la
        self._lb2 = params.lb ** 2
        self._ux = [float(v) for v in U[:, 0]]
        self._uy = [float(v) for v in U[:, 1]]
        self._ieq = params.I_eq if rotor else params.I_eq - params.I_m
        self._meq = params.m_eq
        self._g = params.g
        self._k = params.arm_mass_moment * params.g
        self.pose_floats, self._accel, self.rk4_floats = _compile(self)
        #: the compiled functions themselves, for a caller whose values are floats already (the plant FMU,
        #: every step): ``rk4_floats(t0, t1, t2, w0, w1, w2, tau0, tau1, tau2, dt, substeps, pose)`` -> the new
        #: (t0, t1, t2, w0, w1, w2), what :meth:`rk4_step` calls; ``pose_floats(t0, t1, t2)``, what :meth:`pose`
        #: calls (whose ValueError names the angles; this one's does not)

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
        return self.pose(th)[-3:]

    def pose(self, th) -> tuple:
        """The pose of theta (rad) as :meth:`rk4_step` takes it, 18 floats: per arm the elbow centre (m),
        the sine and the cosine of its angle, then the platform position (x, y, z) in m."""
        try:
            return self.pose_floats(float(th[0]), float(th[1]), float(th[2]))
        except ValueError:
            raise ValueError(f"joint angles theta = ({', '.join(f'{v:.6g}' for v in th)}) rad do not close "
                             f"the kinematic chains (no assembly)") from None

    def positions(self, theta) -> np.ndarray:
        """:meth:`position` of each row of ``theta`` (n, 3) rad, as an (n, 3) array in m: the same floats,
        row by row (each operation of the pose, in the same order, on whole columns; sine and cosine
        by the math module, as the pose takes them). A row whose chains do not close is not finite."""
        with np.errstate(all="ignore"):
            return self._positions(np.asarray(theta, dtype=float))

    def _positions(self, th):
        d, la, lb2 = self._d, self._la, self._lb2
        centres = []
        n = len(th)
        for i in range(3):
            col = th[:, i].tolist()
            s = np.fromiter(map(math.sin, col), float, n)
            c = np.fromiter(map(math.cos, col), float, n)
            rad = d + la * c
            centres.append((rad * self._ux[i], rad * self._uy[i], -la * s))
        (x1, y1, z1), (x2, y2, z2), (x3, y3, z3) = centres
        ax, ay, az = x2 - x1, y2 - y1, z2 - z1
        dn = np.sqrt(ax * ax + ay * ay + az * az)
        ex0, ex1, ex2 = ax / dn, ay / dn, az / dn
        bx, by, bz = x3 - x1, y3 - y1, z3 - z1
        i = ex0 * bx + ex1 * by + ex2 * bz
        wx, wy, wz = bx - i * ex0, by - i * ex1, bz - i * ex2
        j = np.sqrt(wx * wx + wy * wy + wz * wz)
        ey0, ey1, ey2 = wx / j, wy / j, wz / j
        ez0, ez1, ez2 = ex1 * ey2 - ex2 * ey1, ex2 * ey0 - ex0 * ey2, ex0 * ey1 - ex1 * ey0
        x = dn / 2.0
        y = (i * i + j * j) / (2.0 * j) - (i / j) * x
        h2 = lb2 - x * x - y * y
        closed = h2 >= 0.0
        h = np.sqrt(np.where(closed, h2, np.nan))
        h = np.where(ez2 > 0.0, -h, h)
        return np.column_stack((x1 + x * ex0 + y * ey0 + h * ez0, y1 + x * ex1 + y * ey1 + h * ez1,
                                z1 + x * ex2 + y * ey2 + h * ez2))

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

        Solves M thetaddot = tau - G_arm - m_eq Jx^T (Jxdot omega - g_vec) (paper-notes.md): the
        kinematic terms of :meth:`_terms`, then M and the right-hand side, solved by Cramer's rule
        (M is symmetric positive definite, well conditioned), through the closures of :func:`_compile`.
        """
        return list(self._accel(self.pose_floats(float(th[0]), float(th[1]), float(th[2])),
                                float(w[0]), float(w[1]), float(w[2]), float(tau[0]), float(tau[1]), float(tau[2])))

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

    def rk4_step(self, theta, omega, tau, h: float, substeps: int = 1, start=None):
        """Advance (theta rad, omega rad/s) by h seconds under constant tau (N*m) with RK4.

        ``start``: :meth:`pose` of ``theta``, when the caller has it (then it is not computed again).
        Returns new (theta, omega) as lists of 3 floats.
        """
        t0, t1, t2, w0, w1, w2 = self.rk4_floats(float(theta[0]), float(theta[1]), float(theta[2]), float(omega[0]),
                                           float(omega[1]), float(omega[2]), float(tau[0]), float(tau[1]),
                                           float(tau[2]), h / substeps, substeps, start)
        return [t0, t1, t2], [w0, w1, w2]


def friction_rk4(model: ScalarModel, friction):
    """RK4 with joint friction (:class:`components.friction.JointFriction`): the signature of
    :attr:`ScalarModel.rk4_floats` and its stages and update, each stage's torque less the friction at that
    stage's rates (tau - b omega - fc tanh(omega / omega_s)), through the model's pose and acceleration
    closures. For a plant whose friction is not zero; without friction the plant uses ``rk4_floats``, whose
    floats this would give too."""
    pose, accel, torque = model.pose_floats, model._accel, friction.torque

    def stage(P, q0, q1, q2, v0, v1, v2, tau0, tau1, tau2):
        f0, f1, f2 = torque(v0, v1, v2)
        return accel(pose(q0, q1, q2) if P is None else P, v0, v1, v2, tau0 - f0, tau1 - f1, tau2 - f2)

    def rk4(t0, t1, t2, w0, w1, w2, tau0, tau1, tau2, dt, substeps, P):
        half, sixth = 0.5 * dt, dt / 6.0
        for _ in range(substeps):
            a10, a11, a12 = stage(P, t0, t1, t2, w0, w1, w2, tau0, tau1, tau2)
            P = None
            v20, v21, v22 = w0 + half * a10, w1 + half * a11, w2 + half * a12
            a20, a21, a22 = stage(None, t0 + half * w0, t1 + half * w1, t2 + half * w2, v20, v21, v22,
                                  tau0, tau1, tau2)
            v30, v31, v32 = w0 + half * a20, w1 + half * a21, w2 + half * a22
            a30, a31, a32 = stage(None, t0 + half * v20, t1 + half * v21, t2 + half * v22, v30, v31, v32,
                                  tau0, tau1, tau2)
            v40, v41, v42 = w0 + dt * a30, w1 + dt * a31, w2 + dt * a32
            o0, o1, o2 = stage(None, t0 + dt * v30, t1 + dt * v31, t2 + dt * v32, v40, v41, v42, tau0, tau1, tau2)
            t0 = t0 + sixth * (w0 + 2.0 * (v20 + v30) + v40)
            t1 = t1 + sixth * (w1 + 2.0 * (v21 + v31) + v41)
            t2 = t2 + sixth * (w2 + 2.0 * (v22 + v32) + v42)
            w0 = w0 + sixth * (a10 + 2.0 * (a20 + a30) + o0)
            w1 = w1 + sixth * (a11 + 2.0 * (a21 + a31) + o1)
            w2 = w2 + sixth * (a12 + 2.0 * (a22 + a32) + o2)
        return t0, t1, t2, w0, w1, w2

    return rk4


def state_derivative(params: RobotParameters, state, tau):
    """d/dt (theta, omega) = (omega, thetaddot) with the numpy reference model (for solve_ivp)."""
    state = np.asarray(state, dtype=float)
    return np.concatenate((state[3:], forward_dynamics(params, state[:3], state[3:], tau)))


def _compile(model):
    """(pose, accel, rk4) for ``model``: ``pose(t0, t1, t2)`` is :meth:`ScalarModel._centres` and
    :meth:`ScalarModel._fk` as one flat tuple (ValueError when the chains do not close);
    ``accel(pose, w0, w1, w2, tau0, tau1, tau2)`` is :meth:`ScalarModel._terms` at that pose,
    then the acceleration solve; ``rk4(t0, t1, t2, w0, w1, w2, tau0, tau1, tau2, dt, substeps, pose)``
    is ``substeps`` RK4 steps of dt, each of its four stages the pose and the acceleration written out
    in one body (no call, no 18-float tuple built and unpacked per stage; ``pose``, that of (t0, t1, t2)
    or None, spares the first stage its pose). The same float operations in the same order as those
    methods, for the same floats: only names change, and where a product is already known it is
    reused or its sign folded in, which IEEE rounding (symmetric in sign) leaves exact:

    * ``la * s`` is ``-z`` of the elbow centre (``z = (-la) * s``) and ``la * c`` is the term of its
      radius ``d + la * c``;
    * the Jacobian ``Jx = -Qinv diag(bd)`` is formed as ``q * (-bd)``: three negations instead of nine,
      the same floats (a product's sign is that of its factors, zeros included);
    * in Cramer's rule for the symmetric M a cofactor is reused where its mirror is the same product
      of the same two floats.
    """
    d, la, lb2 = model._d, model._la, model._lb2
    nla = -la
    ux0, ux1, ux2 = model._ux
    uy0, uy1, uy2 = model._uy
    meq, ieq, grav, km = model._meq, model._ieq, model._g, model._k
    sin, cos, sqrt = math.sin, math.cos, math.sqrt
    no_assembly = "joint angles do not close the kinematic chains (no assembly)"

    def pose(t0, t1, t2):
        s0 = sin(t0); c0 = cos(t0); rad = d + la * c0
        x1 = rad * ux0; y1 = rad * uy0; z1 = nla * s0
        s1 = sin(t1); c1 = cos(t1); rad = d + la * c1
        x2 = rad * ux1; y2 = rad * uy1; z2 = nla * s1
        s2 = sin(t2); c2 = cos(t2); rad = d + la * c2
        x3 = rad * ux2; y3 = rad * uy2; z3 = nla * s2
        ax = x2 - x1; ay = y2 - y1; az = z2 - z1
        dn = sqrt(ax * ax + ay * ay + az * az)
        ex0 = ax / dn; ex1 = ay / dn; ex2 = az / dn
        bx = x3 - x1; by = y3 - y1; bz = z3 - z1
        i = ex0 * bx + ex1 * by + ex2 * bz
        wx = bx - i * ex0; wy = by - i * ex1; wz = bz - i * ex2
        j = sqrt(wx * wx + wy * wy + wz * wz)
        ey0 = wx / j; ey1 = wy / j; ey2 = wz / j
        ez0 = ex1 * ey2 - ex2 * ey1
        ez1 = ex2 * ey0 - ex0 * ey2
        ez2 = ex0 * ey1 - ex1 * ey0
        x = dn / 2.0
        y = (i * i + j * j) / (2.0 * j) - (i / j) * x
        h2 = lb2 - x * x - y * y
        if not h2 >= 0.0:
            raise ValueError(no_assembly)
        h = sqrt(h2)
        if ez2 > 0.0:
            h = -h
        return (x1, y1, z1, s0, c0, x2, y2, z2, s1, c1, x3, y3, z3, s2, c2,
                x1 + x * ex0 + y * ey0 + h * ez0, y1 + x * ex1 + y * ey1 + h * ez1, z1 + x * ex2 + y * ey2 + h * ez2)

    def accel(P, w0, w1, w2, tau0, tau1, tau2):
        sx0, sy0, sz0, s0, c0, sx1, sy1, sz1, s1, c1, sx2, sy2, sz2, s2, c2, px, py, pz = P
        a = px - sx0; bb = py - sy0; c = pz - sz0
        dd = px - sx1; e = py - sy1; f = pz - sz1
        g = px - sx2; h = py - sy2; k = pz - sz2
        ls = -sz0; cx0 = ls * ux0; cy0 = ls * uy0; cz0 = la * c0
        ls = -sz1; cx1 = ls * ux1; cy1 = ls * uy1; cz1 = la * c1
        ls = -sz2; cx2 = ls * ux2; cy2 = ls * uy2; cz2 = la * c2
        nb0 = -(a * cx0 + bb * cy0 + c * cz0)
        nb1 = -(dd * cx1 + e * cy1 + f * cz1)
        nb2 = -(g * cx2 + h * cy2 + k * cz2)
        A = e * k - f * h; Bc = f * g - dd * k; C = dd * h - e * g
        inv = 1.0 / (a * A + bb * Bc + c * C)
        q00 = A * inv; q01 = (c * h - bb * k) * inv; q02 = (bb * f - c * e) * inv
        q10 = Bc * inv; q11 = (a * k - c * g) * inv; q12 = (c * dd - a * f) * inv
        q20 = C * inv; q21 = (bb * g - a * h) * inv; q22 = (a * e - bb * dd) * inv
        j00 = q00 * nb0; j01 = q01 * nb1; j02 = q02 * nb2
        j10 = q10 * nb0; j11 = q11 * nb1; j12 = q12 * nb2
        j20 = q20 * nb0; j21 = q21 * nb1; j22 = q22 * nb2
        xd0 = j00 * w0 + j01 * w1 + j02 * w2
        xd1 = j10 * w0 + j11 * w1 + j12 * w2
        xd2 = j20 * w0 + j21 * w1 + j22 * w2
        bx0 = xd0 + cx0 * w0; by0 = xd1 + cy0 * w0; bz0 = xd2 + cz0 * w0
        bx1 = xd0 + cx1 * w1; by1 = xd1 + cy1 * w1; bz1 = xd2 + cz1 * w1
        bx2 = xd0 + cx2 * w2; by2 = xd1 + cy2 * w2; bz2 = xd2 + cz2 * w2
        r0 = (bx0 * xd0 + by0 * xd1 + bz0 * xd2
              + (bx0 * cx0 + by0 * cy0 + bz0 * cz0 + la * w0 * (c0 * (a * ux0 + bb * uy0) - c * s0)) * w0)
        r1 = (bx1 * xd0 + by1 * xd1 + bz1 * xd2
              + (bx1 * cx1 + by1 * cy1 + bz1 * cz1 + la * w1 * (c1 * (dd * ux1 + e * uy1) - f * s1)) * w1)
        r2 = (bx2 * xd0 + by2 * xd1 + bz2 * xd2
              + (bx2 * cx2 + by2 * cy2 + bz2 * cz2 + la * w2 * (c2 * (g * ux2 + h * uy2) - k * s2)) * w2)
        b0 = -(q00 * r0 + q01 * r1 + q02 * r2)
        b1 = -(q10 * r0 + q11 * r1 + q12 * r2)
        b2 = -(q20 * r0 + q21 * r1 + q22 * r2) + grav
        r0 = tau0 + km * c0 - meq * (j00 * b0 + j10 * b1 + j20 * b2)
        r1 = tau1 + km * c1 - meq * (j01 * b0 + j11 * b1 + j21 * b2)
        r2 = tau2 + km * c2 - meq * (j02 * b0 + j12 * b1 + j22 * b2)
        m00 = ieq + meq * (j00 * j00 + j10 * j10 + j20 * j20)
        m11 = ieq + meq * (j01 * j01 + j11 * j11 + j21 * j21)
        m22 = ieq + meq * (j02 * j02 + j12 * j12 + j22 * j22)
        m01 = meq * (j00 * j01 + j10 * j11 + j20 * j21)
        m02 = meq * (j00 * j02 + j10 * j12 + j20 * j22)
        m12 = meq * (j01 * j02 + j11 * j12 + j21 * j22)
        # Cramer's rule for the symmetric M: its cofactors pair up (a product and its mirror are the same float)
        A = m11 * m22 - m12 * m12
        B = m12 * m02 - m01 * m22
        C = m01 * m12 - m11 * m02
        det = m00 * A + m01 * B + m02 * C
        D = m02 * m01 - m00 * m12
        return ((r0 * A + r1 * B + r2 * C) / det,
                (r0 * B + r1 * (m00 * m22 - m02 * m02) + r2 * D) / det,
                (r0 * C + r1 * D + r2 * (m00 * m11 - m01 * m01)) / det)

    def rk4(t0, t1, t2, w0, w1, w2, tau0, tau1, tau2, dt, substeps, P):
        # the four stages of each step run the body below, which is pose() then accel() written out (keep
        # the three in step: tests/components/test_fast_paths.py checks them against the reference bit for
        # bit); a stage takes the angles q, the rates v, and gives the acceleration o
        half, sixth = 0.5 * dt, dt / 6.0
        for _ in range(substeps):
            stage, q0, q1, q2, v0, v1, v2 = 1, t0, t1, t2, w0, w1, w2
            while True:
                if P is None:
                    s0 = sin(q0); c0 = cos(q0); lc0 = la * c0; rad = d + lc0
                    sx0 = rad * ux0; sy0 = rad * uy0; sz0 = nla * s0
                    s1 = sin(q1); c1 = cos(q1); lc1 = la * c1; rad = d + lc1
                    sx1 = rad * ux1; sy1 = rad * uy1; sz1 = nla * s1
                    s2 = sin(q2); c2 = cos(q2); lc2 = la * c2; rad = d + lc2
                    sx2 = rad * ux2; sy2 = rad * uy2; sz2 = nla * s2
                    ax = sx1 - sx0; ay = sy1 - sy0; az = sz1 - sz0
                    dn = sqrt(ax * ax + ay * ay + az * az)
                    ex0 = ax / dn; ex1 = ay / dn; ex2 = az / dn
                    bx = sx2 - sx0; by = sy2 - sy0; bz = sz2 - sz0
                    i = ex0 * bx + ex1 * by + ex2 * bz
                    wx = bx - i * ex0; wy = by - i * ex1; wz = bz - i * ex2
                    j = sqrt(wx * wx + wy * wy + wz * wz)
                    ey0 = wx / j; ey1 = wy / j; ey2 = wz / j
                    ez2 = ex0 * ey1 - ex1 * ey0
                    x = dn / 2.0
                    y = (i * i + j * j) / (2.0 * j) - (i / j) * x
                    h2 = lb2 - x * x - y * y
                    if not h2 >= 0.0:
                        raise ValueError(no_assembly)
                    h = sqrt(h2)
                    if ez2 > 0.0:
                        h = -h
                    px = sx0 + x * ex0 + y * ey0 + h * (ex1 * ey2 - ex2 * ey1)
                    py = sy0 + x * ex1 + y * ey1 + h * (ex2 * ey0 - ex0 * ey2)
                    pz = sz0 + x * ex2 + y * ey2 + h * ez2
                else:
                    sx0, sy0, sz0, s0, c0, sx1, sy1, sz1, s1, c1, sx2, sy2, sz2, s2, c2, px, py, pz = P
                    P, lc0, lc1, lc2 = None, la * c0, la * c1, la * c2
                a = px - sx0; bb = py - sy0; c = pz - sz0
                dd = px - sx1; e = py - sy1; f = pz - sz1
                g = px - sx2; h = py - sy2; k = pz - sz2
                ls = -sz0; cx0 = ls * ux0; cy0 = ls * uy0
                ls = -sz1; cx1 = ls * ux1; cy1 = ls * uy1
                ls = -sz2; cx2 = ls * ux2; cy2 = ls * uy2
                nb0 = -(a * cx0 + bb * cy0 + c * lc0)
                nb1 = -(dd * cx1 + e * cy1 + f * lc1)
                nb2 = -(g * cx2 + h * cy2 + k * lc2)
                A = e * k - f * h; Bc = f * g - dd * k; C = dd * h - e * g
                inv = 1.0 / (a * A + bb * Bc + c * C)
                q00 = A * inv; q01 = (c * h - bb * k) * inv; q02 = (bb * f - c * e) * inv
                q10 = Bc * inv; q11 = (a * k - c * g) * inv; q12 = (c * dd - a * f) * inv
                q20 = C * inv; q21 = (bb * g - a * h) * inv; q22 = (a * e - bb * dd) * inv
                j00 = q00 * nb0; j01 = q01 * nb1; j02 = q02 * nb2
                j10 = q10 * nb0; j11 = q11 * nb1; j12 = q12 * nb2
                j20 = q20 * nb0; j21 = q21 * nb1; j22 = q22 * nb2
                xd0 = j00 * v0 + j01 * v1 + j02 * v2
                xd1 = j10 * v0 + j11 * v1 + j12 * v2
                xd2 = j20 * v0 + j21 * v1 + j22 * v2
                bx0 = xd0 + cx0 * v0; by0 = xd1 + cy0 * v0; bz0 = xd2 + lc0 * v0
                bx1 = xd0 + cx1 * v1; by1 = xd1 + cy1 * v1; bz1 = xd2 + lc1 * v1
                bx2 = xd0 + cx2 * v2; by2 = xd1 + cy2 * v2; bz2 = xd2 + lc2 * v2
                r0 = (bx0 * xd0 + by0 * xd1 + bz0 * xd2
                      + (bx0 * cx0 + by0 * cy0 + bz0 * lc0 + la * v0 * (c0 * (a * ux0 + bb * uy0) - c * s0)) * v0)
                r1 = (bx1 * xd0 + by1 * xd1 + bz1 * xd2
                      + (bx1 * cx1 + by1 * cy1 + bz1 * lc1 + la * v1 * (c1 * (dd * ux1 + e * uy1) - f * s1)) * v1)
                r2 = (bx2 * xd0 + by2 * xd1 + bz2 * xd2
                      + (bx2 * cx2 + by2 * cy2 + bz2 * lc2 + la * v2 * (c2 * (g * ux2 + h * uy2) - k * s2)) * v2)
                b0 = -(q00 * r0 + q01 * r1 + q02 * r2)
                b1 = -(q10 * r0 + q11 * r1 + q12 * r2)
                b2 = -(q20 * r0 + q21 * r1 + q22 * r2) + grav
                r0 = tau0 + km * c0 - meq * (j00 * b0 + j10 * b1 + j20 * b2)
                r1 = tau1 + km * c1 - meq * (j01 * b0 + j11 * b1 + j21 * b2)
                r2 = tau2 + km * c2 - meq * (j02 * b0 + j12 * b1 + j22 * b2)
                m00 = ieq + meq * (j00 * j00 + j10 * j10 + j20 * j20)
                m11 = ieq + meq * (j01 * j01 + j11 * j11 + j21 * j21)
                m22 = ieq + meq * (j02 * j02 + j12 * j12 + j22 * j22)
                m01 = meq * (j00 * j01 + j10 * j11 + j20 * j21)
                m02 = meq * (j00 * j02 + j10 * j12 + j20 * j22)
                m12 = meq * (j01 * j02 + j11 * j12 + j21 * j22)
                A = m11 * m22 - m12 * m12
                B = m12 * m02 - m01 * m22
                C = m01 * m12 - m11 * m02
                det = m00 * A + m01 * B + m02 * C
                D = m02 * m01 - m00 * m12
                o0 = (r0 * A + r1 * B + r2 * C) / det
                o1 = (r0 * B + r1 * (m00 * m22 - m02 * m02) + r2 * D) / det
                o2 = (r0 * C + r1 * D + r2 * (m00 * m11 - m01 * m01)) / det
                if stage == 1:
                    a10 = o0; a11 = o1; a12 = o2
                    q0 = t0 + half * w0; q1 = t1 + half * w1; q2 = t2 + half * w2
                    v0 = v20 = w0 + half * o0; v1 = v21 = w1 + half * o1; v2 = v22 = w2 + half * o2
                elif stage == 2:
                    a20 = o0; a21 = o1; a22 = o2
                    q0 = t0 + half * v20; q1 = t1 + half * v21; q2 = t2 + half * v22
                    v0 = v30 = w0 + half * o0; v1 = v31 = w1 + half * o1; v2 = v32 = w2 + half * o2
                elif stage == 3:
                    a30 = o0; a31 = o1; a32 = o2
                    q0 = t0 + dt * v30; q1 = t1 + dt * v31; q2 = t2 + dt * v32
                    v0 = v40 = w0 + dt * o0; v1 = v41 = w1 + dt * o1; v2 = v42 = w2 + dt * o2
                else:
                    break
                stage += 1
            t0 = t0 + sixth * (w0 + 2.0 * (v20 + v30) + v40)
            t1 = t1 + sixth * (w1 + 2.0 * (v21 + v31) + v41)
            t2 = t2 + sixth * (w2 + 2.0 * (v22 + v32) + v42)
            w0 = w0 + sixth * (a10 + 2.0 * (a20 + a30) + o0)
            w1 = w1 + sixth * (a11 + 2.0 * (a21 + a31) + o1)
            w2 = w2 + sixth * (a12 + 2.0 * (a22 + a32) + o2)
        return t0, t1, t2, w0, w1, w2

    return pose, accel, rk4
