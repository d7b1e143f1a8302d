"""Samples per segment chosen from a path tolerance (m) instead of given (eqs. 27-33).

The quintic joint spline through the IK of the interpolation points leaves the
straight Cartesian segments between its samples, most just after each corner.
:func:`samples_for_tolerance` finds the smallest number n of interpolation points
per segment for which the platform path FK(theta(t)) stays within a tolerance of
the straight segments.

How the deviation is measured (:func:`max_path_deviation`): the path is sampled
20 times per spline interval, as :func:`components.joint_spline.path_deviation`
does, and then every local maximum of that sampling within a factor 0.5 of the
largest is refined by a bounded scalar maximisation (Brent) over its two
neighbouring sampling intervals, to 1e-10 s in time. The refinement matters: at
the paper's star with n = 10 the 20-per-interval sampling gives 0.30281 mm and the
maximum is 0.30325 mm (1.5e-3 relative, 0.45 um low); at n = 20 both give
0.03804 mm. The distance is to the nearest of all the straight segments
(components.cartesian.distance_to_polyline).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .cartesian import CartesianPlan, distance_to_polyline
from .joint_spline import JointPlan
from .kinematics import forward_kinematics
from .parameters import ParameterError, RobotParameters


@dataclass(frozen=True)
class ToleranceChoice:
    """The chosen number of samples per segment, its joint plan and its measured deviation."""

    samples_per_segment: int
    deviation: float        #: largest distance of the platform path from the straight segments, m
    time: float             #: when it happens, s
    plan: JointPlan


def _distance(params, plan: JointPlan, waypoints, t) -> np.ndarray:
    return distance_to_polyline(forward_kinematics(params, plan.derivatives(np.atleast_1d(t))), waypoints)


def max_path_deviation(params: RobotParameters, plan: JointPlan, waypoints, samples_per_interval: int = 20):
    """Largest distance (m) of the platform path FK(theta(t)) from the polyline, and its time (s).

    Sampled ``samples_per_interval`` times per spline interval, then refined (module notes).
    scipy (optimize, and interpolate for the spline) is imported here, not with the module.
    """
    from scipy.optimize import minimize_scalar

    waypoints = np.asarray(waypoints, float)
    t = np.linspace(plan.t_start, plan.t_end, samples_per_interval * (len(plan.times) - 1) + 1)
    d = _distance(params, plan, waypoints, t)
    inner = np.flatnonzero((d[1:-1] >= d[:-2]) & (d[1:-1] >= d[2:])) + 1
    candidates = [k for k in inner if d[k] >= 0.5 * d.max()] + [int(np.argmax(d))]
    best_d, best_t = float(d.max()), float(t[np.argmax(d)])
    for k in set(candidates):
        lo, hi = t[max(k - 1, 0)], t[min(k + 1, len(t) - 1)]
        res = minimize_scalar(lambda x: -_distance(params, plan, waypoints, x)[0], bounds=(lo, hi),
                              method="bounded", options={"xatol": 1e-10})
        if -res.fun > best_d:
            best_d, best_t = float(-res.fun), float(res.x)
    return best_d, best_t


def samples_for_tolerance(params: RobotParameters, plan: CartesianPlan, tolerance: float, ends: str = "rest",
                          max_samples: int = 1000) -> ToleranceChoice:
    """The smallest n (samples per segment) whose joint spline stays within ``tolerance`` (m).

    The deviation shrinks as n grows (measured on the star for n = 1..40: it does
    so at every step), so n is found by doubling from 1 until the tolerance is met
    and bisecting below: n meets it and n - 1 does not (or n = 1). Raises
    ParameterError when ``tolerance`` is not a number > 0, or when even
    ``max_samples`` does not meet it.
    """
    if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)) or not (
            math.isfinite(tolerance) and tolerance > 0.0):
        raise ParameterError(f"path_tolerance={tolerance!r} must be a finite number of metres > 0")
    if isinstance(max_samples, bool) or not isinstance(max_samples, int) or max_samples < 1:
        raise ParameterError(f"max_samples={max_samples!r} must be an integer >= 1")

    cache = {}

    def measure(n):
        if n not in cache:
            joint = JointPlan.from_cartesian(params, plan, n, ends)
            cache[n] = (joint,) + max_path_deviation(params, joint, plan.waypoints)
        return cache[n]

    lo, hi = 0, 1             # lo fails (0: no plan), hi is the candidate
    while measure(hi)[1] > tolerance:
        if hi >= max_samples:
            raise ParameterError(
                f"path_tolerance={tolerance!r} m is not met with up to {max_samples} samples per segment "
                f"(deviation {measure(hi)[1]:.3g} m at {hi})")
        lo, hi = hi, min(2 * hi, max_samples)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if measure(mid)[1] <= tolerance:
            hi = mid
        else:
            lo = mid
    joint, deviation, when = measure(hi)
    return ToleranceChoice(hi, deviation, when, joint)
