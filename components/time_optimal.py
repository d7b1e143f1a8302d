"""Time-optimal timing of the combined method's joint path by TOPP-RA (toppra, optional).

The geometric path is the quintic joint spline of the combined method (eqs. 28-33),
theta(s), as a path in its own parameter s (the time of the fixed-timing plan, s).
:func:`time_optimal_plan` re-times it, s = s(t), as fast as the joint velocity,
acceleration and torque limits of :class:`~components.limits.JointLimits` allow
(torque: the full inverse dynamics with the payload, eq. 13, which is linear in
s'' and s'^2 along a path, as TOPP-RA needs):

    omega = theta'(s) s',  alpha = theta'(s) s'' + theta''(s) s'^2.

TOPP-RA (Pham and Pham 2018, package ``toppra`` 0.6) returns the path velocity s'
at grid points s_0 .. s_N, rest to rest; between grid points the path acceleration
s'' is constant (toppra's ``ParametrizeConstAccel``), so s(t) is piecewise
quadratic and evaluated in closed form. The grid holds every spline knot, each
spline interval cut into ``grid_per_interval`` equal parts, and the first and last
intervals graded towards the ends (``_grid``).

Jerk is not limited in this mode: s'' is piecewise constant, so the joint
acceleration jumps at the grid points (impulsive jerk). The jerk limit is checked
on the result and reported (components.limits.measure_peaks), and need not hold;
the enforced quantities are :data:`ENFORCED`.

Between grid points TOPP-RA's constraints are not enforced, and the limits are
exceeded slightly. Measured at the paper's star (2 rad/s, 20 rad/s^2, 1.2 N*m), first
solve: on a uniform grid of 4001 points acceleration overshoots by 1.8 %, in the
last stages, where the "rest" ends make theta'(s) vanish and a finer grid does not
help; so the first and last spline intervals are graded towards the ends (see
``_grid``), which leaves 0.042 % (acceleration), 0.0006 % (velocity) and 0.011 %
(torque) with the default 40 parts per interval (4133 points). Then each solve is
verified densely (``check_points`` instants per stage, both ends included) and every
limit that was exceeded is tightened by its overshoot ratio for a re-solve, until
all hold with a margin of 1e-5 (:data:`CHECK_MARGIN`): 2 solves at the star,
costing 0.02 % of cycle time (2.2025 s -> 2.2029 s). The promise: at ``check_points`` evenly spaced
instants of every stage |omega|, |alpha|, |tau| <= (1 - 1e-5) limit; in between they
are smooth, and none exceeds its limit on a 5 us grid at the star.

toppra (tested with 0.6.10) is imported only when :func:`time_optimal_plan` runs;
importing this module, or any other of components, does not import it.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from . import batch, dynamics
from .joint_spline import JointPlan
from .limits import JointLimits
from .parameters import ParameterError, RobotParameters

ENFORCED = ("velocity", "acceleration", "torque")
"""The quantities a time-optimal plan meets by construction; jerk is only reported."""
CHECK_MARGIN = 1e-5
"""Relative margin kept below each limit at the check points, for the excursions between them
(up to 7e-6 relative found on a 5 us grid at the star with 9 check points per stage)."""
TIMINGS = ("fixed", "time_optimal")
"""Planner timings: the paper's LSPB timing (eqs. 23-27), or this module's."""


def check_timing(timing: str, mode: str) -> None:
    """Raise ParameterError unless ``timing`` is known and fits the planner ``mode``.

    "time_optimal" re-times the combined method's joint spline; the cartesian mode
    (IK of the LSPB plan at each instant) has no joint path to re-time, so it is refused.
    """
    if timing not in TIMINGS:
        raise ParameterError(f"timing={timing!r} must be one of {list(TIMINGS)}")
    if timing == "time_optimal" and mode != "combined":
        raise ParameterError(f"timing='time_optimal' needs mode='combined' (it re-times the quintic joint "
                             f"spline); mode={mode!r} plays the LSPB plan through IK and has no joint path to re-time")


@dataclass(frozen=True)
class TimeOptimalPlan:
    """A joint path theta(s) re-timed as s(t) with piecewise-constant s'' (rad, s).

    Same evaluation interface as :class:`~components.joint_spline.JointPlan`:
    :meth:`evaluate` (t in s) gives theta, omega, alpha, jerk, holding the first
    point at rest before ``t_start`` and the last after ``t_end``. Build with
    :func:`time_optimal_plan`.
    """

    path: JointPlan             #: the geometric path theta(s); s is its own time parameter, s
    grid: np.ndarray            #: (N+1,) path parameters s_i of the grid points, s
    sdot: np.ndarray            #: (N+1,) path velocity ds/dt at the grid points (1: the fixed timing)
    sddot: np.ndarray           #: (N,) constant path acceleration on each stage, 1/s
    stage_times: np.ndarray     #: (N+1,) times t_i at the grid points, s (t_0 = t_start)
    limits: JointLimits         #: the limits asked for
    solved_limits: JointLimits  #: the (tightened) limits of the last TOPP-RA solve
    solves: int                 #: TOPP-RA solves run (1 + re-solves with tightened limits)
    segment_starts: np.ndarray | None  #: times at which the path enters each Cartesian segment, s
    _t: tuple                   #: stage start times, plain floats (for bisect)
    _stages: tuple              #: (s_i, sdot_i, sddot_i) per stage, plain floats

    @property
    def t_start(self) -> float:
        return float(self.stage_times[0])

    @property
    def t_end(self) -> float:
        """End of the motion, s (the cycle time is t_end - t_start)."""
        return float(self.stage_times[-1])

    def evaluate(self, t: float):
        """theta (rad), omega (rad/s), alpha (rad/s^2), jerk (rad/s^3) at t (s), each (3,).

        jerk is theta''' s'^3 + 3 theta'' s' s'' inside a stage; the impulses at the
        grid points, where alpha jumps, are not in it (limits.measure_peaks sees them).
        """
        times = self._t
        if t <= times[0] or t >= times[-1]:
            theta = self.path.samples[0] if t <= times[0] else self.path.samples[-1]
            return theta.copy(), np.zeros(3), np.zeros(3), np.zeros(3)
        i = bisect.bisect_right(times, t) - 1
        s0, sd0, u = self._stages[i]
        dt = t - times[i]
        sd = sd0 + u * dt
        d = self.path.parameter_derivatives(s0 + dt * (sd0 + 0.5 * u * dt))
        sd2 = sd * sd
        # chain rule in one product: rows theta, omega, alpha, jerk from d^k theta / ds^k
        out = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, sd, 0.0, 0.0], [0.0, u, sd2, 0.0],
                        [0.0, 0.0, 3.0 * sd * u, sd2 * sd]]) @ d
        return out[0], out[1], out[2], out[3]

    def path_state(self, times):
        """Path parameter s (s), path velocity s' and acceleration s'' (1/s) at times (s), each (len,).

        Held at the ends, at rest, outside [t_start, t_end].
        """
        times = np.asarray(times, dtype=float)
        i = np.clip(np.searchsorted(self.stage_times, times, side="right") - 1, 0, len(self.sddot) - 1)
        dt = np.clip(times, self.stage_times[0], self.stage_times[-1]) - self.stage_times[i]
        u = self.sddot[i]
        s = np.minimum(self.grid[i] + dt * (self.sdot[i] + 0.5 * u * dt), self.grid[-1])
        sd = self.sdot[i] + u * dt
        outside = (times <= self.stage_times[0]) | (times >= self.stage_times[-1])
        return s, np.where(outside, 0.0, sd), np.where(outside, 0.0, u)

    def sample(self, times):
        """theta, omega, alpha at many times (s), each (len(times), 3), from the scipy spline.

        The vectorised counterpart of :meth:`evaluate` (used to check the limits).
        """
        s, sd, u = self.path_state(times)
        return _joint_motion(self.path, s, sd, u)


def _joint_motion(path: JointPlan, s, sd, u):
    d1, d2 = path.derivatives(s, 1), path.derivatives(s, 2)
    return path.derivatives(s), d1 * sd[:, None], d1 * u[:, None] + d2 * (sd * sd)[:, None]


def _grid(path: JointPlan, per_interval: int, min_velocity: float, end_ratio: float = 1.05) -> np.ndarray:
    """Grid of path parameters (s): every spline knot, each interval cut in per_interval equal parts,
    and the first and last interval graded geometrically (ratio end_ratio) towards the ends.

    With "rest" ends theta'(s) vanishes quadratically at both ends, so over a uniform
    stage near an end the constraint coefficients change by a large factor and the
    constant-s'' timing overshoots there (1.8 % in acceleration at the star, whatever
    the grid size); graded stages change them by about 10 % at most. Graded points
    stop where max_j |theta_j'(s)| < 1e-3 min(max_velocity): closer to a rest end the
    path velocity bound passes 1e3 (x = s'^2 > 1e6) and toppra's solver, whose
    variables are bounded by 1e8, fails.
    """
    knots = np.asarray(path.times, float)
    frac = np.arange(per_interval) / per_interval
    uniform = np.append((knots[:-1, None] + frac[None, :] * np.diff(knots)[:, None]).ravel(), knots[-1])
    shrink = end_ratio ** -np.arange(1.0, math.ceil(math.log(1e3) / math.log(end_ratio)) + 1)
    ends = np.concatenate((knots[0] + (knots[1] - knots[0]) * shrink, knots[-1] - (knots[-1] - knots[-2]) * shrink))
    moving = np.max(np.abs(path.derivatives(ends, 1)), axis=1) >= 1e-3 * min_velocity
    return np.unique(np.concatenate((uniform, ends[moving])))


def _stage_table(grid, sdot):
    """Per stage: path acceleration u_i = (x_{i+1} - x_i) / (2 ds), x = s'^2, and duration 2 ds / (s'_i + s'_{i+1})."""
    ds = np.diff(grid)
    x = sdot * sdot
    return (x[1:] - x[:-1]) / (2.0 * ds), 2.0 * ds / (sdot[:-1] + sdot[1:])


class PathGeometry:
    """The spline theta(s) as toppra's geometric path (duck-typed AbstractGeometricPath)."""

    dof = 3

    def __init__(self, plan: JointPlan):
        self._plan = plan
        self.path_interval = np.array([plan.t_start, plan.t_end])

    def __call__(self, ss, order=0):
        return self._plan.derivatives(np.atleast_1d(np.asarray(ss, float)), order).reshape(
            np.shape(ss) + (3,))

    def eval(self, ss):
        return self(ss, 0)

    def evald(self, ss):
        return self(ss, 1)

    def evaldd(self, ss):
        return self(ss, 2)


def torque_constraint(params: RobotParameters, tau_max, interpolation):
    """toppra's JointTorqueConstraint, its coefficients computed for all grid points at once.

    Same coefficients as the stock class with inv_dyn = dynamics.inverse_dynamics
    (the tests compare them): c = tau(q, 0, 0), a = tau(q, 0, q') - c,
    b = tau(q, q', q'') - c; rows only for the joints with a finite limit.
    """
    import toppra.constraint as tc
    from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate

    finite = [j for j in range(3) if math.isfinite(tau_max[j])]

    class TorqueConstraint(tc.JointTorqueConstraint):
        def compute_constraint_params(self, path, gridpoints):
            q, qs, qss = (path(gridpoints, k) for k in range(3))
            zero = np.zeros_like(q)
            c = batch.inverse_dynamics(params, q, zero, zero)
            a = batch.inverse_dynamics(params, q, zero, qs) - c
            b = batch.inverse_dynamics(params, q, qs, qss) - c
            eye = np.eye(3)[finite]
            F = np.vstack([eye, -eye])
            g = np.concatenate([np.asarray(tau_max, float)[finite]] * 2)
            if self.discretization_type == tc.DiscretizationType.Interpolation:
                return canlinear_colloc_to_interpolate(a, b, c, F, g, None, None, gridpoints, identical=True)
            return a, b, c, F, g, None, None

    lim = np.array([[-t, t] if math.isfinite(t) else [-1.0, 1.0] for t in tau_max])
    scheme = tc.DiscretizationType.Interpolation if interpolation else tc.DiscretizationType.Collocation
    return TorqueConstraint(lambda q, qd, qdd: dynamics.inverse_dynamics(params, q, qd, qdd), lim,
                            np.zeros(3), discretization_scheme=scheme)


def _solve(params, path, grid, limits: JointLimits):
    """One TOPP-RA solve, rest to rest: the path velocity s' at the grid points."""
    try:
        import toppra.algorithm as ta
        import toppra.constraint as tc
    except ImportError as exc:
        raise ParameterError(f"timing='time_optimal' needs the optional package toppra 0.6 "
                             f"(pip install 'toppra>=0.6.10,<0.7'): {exc}") from None

    interp = tc.DiscretizationType.Interpolation
    vel = np.array(limits.max_velocity)
    acc = np.array(limits.max_acceleration)
    constraints = [tc.JointVelocityConstraint(np.stack([-vel, vel], axis=1)),
                   tc.JointAccelerationConstraint(np.stack([-acc, acc], axis=1), discretization_scheme=interp)]
    if any(math.isfinite(t) for t in limits.max_torque):
        constraints.append(torque_constraint(params, limits.max_torque, interpolation=True))
    algorithm = ta.TOPPRA(constraints, PathGeometry(path), gridpoints=grid, solver_wrapper="seidel",
                          parametrizer="ParametrizeConstAccel")
    algorithm.compute_parameterization(0.0, 0.0)
    data = algorithm.problem_data
    if data.sd_vec is None or not np.all(np.isfinite(data.sd_vec)):
        raise ParameterError(f"time-optimal timing failed: TOPP-RA returned {data.return_code}; "
                             f"the limits may be infeasible on this path (torque below the holding torque?)")
    return np.maximum(np.asarray(data.sd_vec, float), 0.0)


def _dense_ratios(params, path, grid, sdot, limits: JointLimits, check_points: int):
    """max |quantity| / limit per joint for velocity, acceleration, torque over check_points per stage."""
    u, dt = _stage_table(grid, sdot)
    tau = np.linspace(0.0, 1.0, check_points)[None, :] * dt[:, None]      # (N, K)
    sd0, s0 = sdot[:-1, None], grid[:-1, None]
    s = np.minimum((s0 + tau * (sd0 + 0.5 * u[:, None] * tau)).ravel(), grid[-1])
    sd = (sd0 + u[:, None] * tau).ravel()
    uu = np.repeat(u, check_points)
    theta, omega, alpha = _joint_motion(path, s, sd, uu)
    torque = batch.inverse_dynamics(params, theta, omega, alpha)
    return {q: np.max(np.abs(v), axis=0) / np.array(limits.of(q))
            for q, v in (("velocity", omega), ("acceleration", alpha), ("torque", torque))}


def _tightened(solved: JointLimits, asked: JointLimits, ratios, margin: float) -> JointLimits:
    """The solve's limits; each one whose peak / asked limit passes 1 - margin is divided by that
    ratio and lowered by 2 margin more."""
    new = {}
    for q in ENFORCED:
        values = np.array(solved.of(q))
        over = ratios[q] > 1.0 - margin
        values[over] = values[over] / ratios[q][over] * (1.0 - 2.0 * margin)
        new[f"max_{q}"] = tuple(values)
    return JointLimits(max_jerk=asked.max_jerk, **new)


def time_optimal_plan(params: RobotParameters, path: JointPlan, limits: JointLimits, *,
                      grid_per_interval: int = 40, check_points: int = 9, max_solves: int = 6,
                      segment_starts=None) -> TimeOptimalPlan:
    """Re-time the joint spline ``path`` as fast as ``limits`` allow (velocity, acceleration, torque).

    Every joint needs a finite ``max_velocity`` and ``max_acceleration``; torque
    limits may be inf (not imposed); ``max_jerk`` is not imposed (module notes).
    The motion starts at ``path.t_start`` and ends at rest at ``t_end``. Limits
    are verified at ``check_points`` instants per grid stage and tightened by their
    overshoot for a re-solve, at most ``max_solves`` solves in all (module notes).
    ``segment_starts``: the Cartesian segment start times in the path's own clock
    (CartesianPlan.starts), mapped to the new clock for the plan's peak reports.

    Raises ParameterError for unusable limits or settings, or when TOPP-RA finds
    no timing (e.g. a torque limit below the holding torque).
    """
    if not isinstance(path, JointPlan):
        raise ParameterError(f"time-optimal timing re-times a JointPlan (combined mode), got {type(path).__name__}")
    if not isinstance(limits, JointLimits):
        raise ParameterError(f"limits={limits!r} must be a JointLimits")
    for name in ("max_velocity", "max_acceleration"):
        for j, v in enumerate(getattr(limits, name), start=1):
            if not math.isfinite(v):
                raise ParameterError(f"time-optimal timing needs a finite {name} for every joint; joint {j} has {v}")
    for name, value, low in (("grid_per_interval", grid_per_interval, 1), ("check_points", check_points, 2),
                             ("max_solves", max_solves, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ParameterError(f"{name}={value!r} must be an integer >= {low}")

    grid = _grid(path, grid_per_interval, min(limits.max_velocity))
    solved = limits
    for solves in range(1, max_solves + 1):
        sdot = _solve(params, path, grid, solved)
        ratios = _dense_ratios(params, path, grid, sdot, limits, check_points)
        if all(np.all(r <= 1.0 - CHECK_MARGIN) for r in ratios.values()):
            break
        if solves == max_solves:
            worst = max(ENFORCED, key=lambda q: float(np.max(ratios[q])))
            raise ParameterError(f"time-optimal timing still exceeds max_{worst} by "
                                 f"{100 * (float(np.max(ratios[worst])) - 1):.3g} % after {max_solves} solves")
        solved = _tightened(solved, limits, ratios, CHECK_MARGIN)
    return _build(path, grid, sdot, limits, solved, solves, segment_starts)


def _build(path, grid, sdot, limits, solved, solves, segment_starts) -> TimeOptimalPlan:
    u, dt = _stage_table(grid, sdot)
    times = path.t_start + np.concatenate(([0.0], np.cumsum(dt)))
    starts = None
    if segment_starts is not None:
        starts = _time_at(grid, sdot, u, times, np.asarray(segment_starts, float))
    stages = tuple((float(a), float(b), float(c)) for a, b, c in zip(grid[:-1], sdot[:-1], u))
    return TimeOptimalPlan(path, grid, sdot, u, times, limits, solved, solves, starts,
                           tuple(float(t) for t in times), stages)


def _time_at(grid, sdot, u, times, s):
    """The times (s) at which the path parameter reaches s (inverse of s(t))."""
    i = np.clip(np.searchsorted(grid, s, side="right") - 1, 0, len(u) - 1)
    ds = np.clip(s - grid[i], 0.0, None)
    # solve s_i + sd_i tau + u tau^2 / 2 = s in the stable form 2 ds / (sd_i + sqrt(sd_i^2 + 2 u ds))
    root = np.sqrt(np.maximum(sdot[i] ** 2 + 2.0 * u[i] * ds, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(ds > 0.0, 2.0 * ds / (sdot[i] + root), 0.0)
    return times[i] + tau
