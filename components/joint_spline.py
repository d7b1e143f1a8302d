"""Joint-space planner: IK of the Cartesian interpolation points, then a quintic spline (eqs. 28-33).

The interpolation points of a :class:`~components.cartesian.CartesianPlan` are
mapped through inverse kinematics to joint samples theta_k (rad) at times t_k (s)
and interpolated by a quintic spline with knots at the samples, so that joint
velocity, acceleration and jerk are continuous. With uniform samples this is the
paper's uniform quintic B-spline (eq. 33, solved by
``scipy.interpolate.make_interp_spline``, a banded solve linear in the number of
samples). End conditions:

* ``"rest"`` (default): 1st and 2nd derivative zero at both ends, so the robot
  starts and stops at rest;
* ``"paper"``: eq. 32, 2nd and 3rd derivative zero at both ends.

scipy is imported only to make a spline (:func:`quintic_spline`) and to evaluate it as a
scipy ``BSpline`` (:attr:`JointPlan.spline`, :meth:`JointPlan.derivatives`): a
:class:`JointPlan` holds the spline as its knots, coefficients and degree, and what a
co-simulation evaluates (:meth:`JointPlan.evaluate`, :meth:`JointPlan.evaluate_many`,
:meth:`JointPlan.parameter_derivatives`) uses only its cached Taylor coefficients, so a
plan loaded from components.plan_cache runs without importing scipy (about 0.35 s).
"""
from __future__ import annotations

import bisect
from itertools import repeat
from dataclasses import dataclass
from functools import cached_property
from math import factorial

import numpy as np

from .cartesian import CartesianPlan, distance_to_polyline
from .kinematics import WorkspaceError, forward_kinematics, inverse_kinematics
from .parameters import ParameterError, RobotParameters

END_CONDITIONS = {"rest": (1, 2), "paper": (2, 3)}
"""End condition name -> the two derivative orders set to zero at both ends."""


def ik_samples(params: RobotParameters, points) -> np.ndarray:
    """Joint angles (rad) of Cartesian points (m), shape (M, 3); WorkspaceError names the sample."""
    try:
        return inverse_kinematics(params, points)
    except WorkspaceError as exc:
        raise WorkspaceError(f"interpolation {exc}", exc.point, exc.index) from None


def quintic_spline(times, samples, ends: str = "rest"):
    """Interpolating quintic spline through (times s, samples (M, 3)) with the given end conditions,
    a ``scipy.interpolate.BSpline``."""
    from scipy.interpolate import make_interp_spline

    if ends not in END_CONDITIONS:
        raise ParameterError(f"ends={ends!r} is not one of {sorted(END_CONDITIONS)}")
    times = np.asarray(times, dtype=float)
    if len(times) < 2 or np.any(np.diff(times) <= 0.0):
        raise ParameterError("spline sample times must be at least 2 and strictly increasing")
    samples = np.asarray(samples, float)
    zero = np.zeros(samples.shape[1:])
    side = [(order, zero) for order in END_CONDITIONS[ends]]
    return make_interp_spline(times, samples, k=5, bc_type=(side, side))


@dataclass(frozen=True)
class JointPlan:
    """Quintic joint-space plan theta(t) (rad), evaluated at any time t (s).

    Holds still (zero rates) before the first and after the last sample. Build
    with :meth:`from_cartesian` or :meth:`from_samples`. The spline is kept as its B-spline
    knots, coefficients and degree; :attr:`spline` is the scipy ``BSpline`` made of them
    when first asked for (the only use of scipy after planning, module notes).
    """

    times: np.ndarray     #: (M,) sample times, s
    samples: np.ndarray   #: (M, 3) joint samples, rad
    ends: str             #: end condition, "rest" or "paper"
    knots: np.ndarray     #: the spline's knot vector, s
    coefficients: np.ndarray  #: (len(knots) - degree - 1, 3) B-spline coefficients, rad
    degree: int           #: the spline's degree (5)
    _breaks: tuple        #: interval start times, s (plain floats, for bisect)
    _coef: np.ndarray     #: (intervals, 4, 6, 3): derivative order, power (ascending), joint

    def __post_init__(self) -> None:
        knots, coefficients = np.shape(self.knots), np.shape(self.coefficients)
        if isinstance(self.degree, bool) or not isinstance(self.degree, int) or self.degree < 0:
            raise ParameterError(f"degree={self.degree!r} must be an integer >= 0")
        if len(knots) != 1 or len(coefficients) != 2 or coefficients[0] != knots[0] - self.degree - 1:
            raise ParameterError(f"a degree {self.degree} spline with knots of shape {knots} needs "
                                 f"coefficients of shape ({knots[0] - self.degree - 1 if knots else '?'}, 3), "
                                 f"not {coefficients}")

    @cached_property
    def spline(self):
        """The spline theta(t) (rad) as a ``scipy.interpolate.BSpline`` (imports scipy), made once."""
        from scipy.interpolate import BSpline

        return BSpline.construct_fast(self.knots, self.coefficients, self.degree)

    def __getstate__(self) -> dict:
        """The fields only: a pickled plan (components.plan_cache) holds no scipy object."""
        state = dict(self.__dict__)
        state.pop("spline", None)
        return state

    @classmethod
    def from_samples(cls, times, samples, ends: str = "rest") -> "JointPlan":
        """Interpolate joint samples (rad) at times (s)."""
        spline = quintic_spline(times, samples, ends)
        breaks = np.unique(spline.t[5:-5])
        starts, mids = breaks[:-1], 0.5 * (breaks[:-1] + breaks[1:])
        # Taylor coefficients on each interval; the 5th derivative is constant inside it
        asc = np.stack([spline(starts, nu=k) / factorial(k) for k in range(5)]
                       + [spline(mids, nu=5) / 120.0], axis=1)          # (intervals, 6, 3)
        coef = np.zeros((len(starts), 4, 6, 3))
        coef[:, 0] = asc
        for order in range(1, 4):
            coef[:, order, :5] = coef[:, order - 1, 1:] * np.arange(1, 6)[None, :, None]
        return cls(np.asarray(times, float), np.asarray(samples, float), ends, spline.t, spline.c, int(spline.k),
                   tuple(float(v) for v in starts), coef)

    @classmethod
    def from_cartesian(cls, params: RobotParameters, plan: CartesianPlan, samples_per_segment: int,
                       ends: str = "rest") -> "JointPlan":
        """IK of the plan's n interpolation points per segment, then the quintic spline (eqs. 28-33)."""
        times, points, _ = plan.interpolation_points(samples_per_segment)
        return cls.from_samples(times, ik_samples(params, points), ends)

    @property
    def t_start(self) -> float:
        return float(self.times[0])

    @property
    def t_end(self) -> float:
        return float(self.times[-1])

    def evaluate(self, t: float):
        """theta (rad), thetadot (rad/s), thetaddot (rad/s^2), jerk (rad/s^3) at t (s), each (3,)."""
        if t <= self.times[0] or t >= self.times[-1]:
            theta = self.samples[0] if t <= self.times[0] else self.samples[-1]
            # outside the plan the robot holds still at the end sample
            return theta.copy(), np.zeros(3), np.zeros(3), np.zeros(3)
        out = self.parameter_derivatives(t)           # (4, 3); inside the plan nothing is clamped
        return out[0], out[1], out[2], out[3]

    def parameter_derivatives(self, s: float) -> np.ndarray:
        """theta(s) and its first three derivatives with respect to the spline parameter s, shape (4, 3).

        The spline's parameter is this plan's own time (s), so the rows are in rad, rad/s,
        rad/s^2, rad/s^3 per unit of s. Unlike :meth:`evaluate` there is no hold at rest:
        s is clamped to [t_start, t_end] and the end values are the spline's own (with
        ``ends="paper"`` the first derivative is not zero there). Used to re-time the path
        (components.time_optimal); same cached coefficients as :meth:`evaluate`.
        """
        breaks = self._breaks
        s = min(max(s, breaks[0]), float(self.times[-1]))
        i = max(bisect.bisect_right(breaks, s) - 1, 0)
        dt = s - breaks[i]
        powers = np.array([1.0, dt, dt * dt, dt ** 3, dt ** 4, dt ** 5])
        return powers @ self._coef[i]

    def evaluate_many(self, times) -> np.ndarray:
        """:meth:`evaluate`'s theta, thetadot and thetaddot at each of ``times`` (s), shape (len, 3, 3):
        the same floats, time by time.

        Every float operation is the one :meth:`evaluate` makes for that time, on whole arrays: the
        interval by the same comparisons, the powers of dt as the same Python float powers (``pow`` on
        each float, not numpy's power, which may be vectorised differently), and the products with the
        interval's coefficients by numpy's matmul of each time's powers, which goes to BLAS as the
        same vector-matrix product as evaluate's (a summation numpy's elementwise operations could
        not reproduce; tests/components/test_planners.py checks the equality).
        """
        t = np.asarray(times, dtype=float)
        out = np.zeros((len(t), 3, 3))
        first, last = self.times[0], self.times[-1]
        out[t <= first, 0] = self.samples[0]
        out[(t >= last) & ~(t <= first), 0] = self.samples[-1]
        inside = np.flatnonzero(~((t <= first) | (t >= last)))
        if not len(inside):
            return out
        breaks = np.asarray(self._breaks)
        s = np.minimum(np.maximum(t[inside], self._breaks[0]), float(last))
        interval = np.maximum(np.searchsorted(breaks, s, side="right") - 1, 0)
        dt = s - breaks[interval]
        listed = dt.tolist()
        powers = np.empty((len(inside), 6))
        powers[:, 0], powers[:, 1], powers[:, 2] = 1.0, dt, dt * dt
        for power in (3, 4, 5):
            powers[:, power] = np.fromiter(map(pow, listed, repeat(power)), float, len(listed))
        # one matmul per run of times in one interval: each row's (6,) @ (3, 6, 3), as evaluate's
        cuts = np.flatnonzero(np.diff(interval)) + 1
        for a, b in zip(np.concatenate(([0], cuts)), np.concatenate((cuts, [len(inside)]))):
            out[inside[a:b]] = np.matmul(powers[a:b, None, None, :], self._coef[interval[a], :3])[:, :, 0, :]
        return out

    def derivatives(self, times, order: int = 0) -> np.ndarray:
        """The order-th derivative of theta at an array of times (inside the plan), (len, 3)."""
        return self.spline(np.asarray(times, float), nu=order)


def path_deviation(params: RobotParameters, plan: JointPlan, waypoints, samples_per_interval: int = 20) -> float:
    """Largest distance (m) of the smoothed platform path FK(theta(t)) from the straight segments.

    The path is sampled ``samples_per_interval`` times per spline interval; each
    point is compared with the nearest of the polyline's segments.
    """
    t = np.linspace(plan.t_start, plan.t_end, samples_per_interval * (len(plan.times) - 1) + 1)
    p = forward_kinematics(params, plan.derivatives(t))
    return float(np.max(distance_to_polyline(p, waypoints)))
