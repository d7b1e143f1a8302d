"""Joint limits, and a plan checked against them: peaks, a named error, or uniform slowing.

Per joint i = 1..3 four quantities are limited (:class:`JointLimits`): velocity
(rad/s), acceleration (rad/s^2), jerk (rad/s^3) and torque (N*m), the torque being
the inverse dynamics of the planned motion, tau = M alpha + C omega + G (eq. 13),
with the robot's payload (``RobotParameters.payload`` is part of m_eq, eqs. 21-22).

How a plan is measured (:func:`measure_peaks`)
    The plan is sampled where the co-simulation samples it: t_k = t_start + k h,
    k = -1 .. n + 1 with n h >= t_end - t_start, h = ``sample_time`` (default 0.5 ms,
    the paper's step), so the step into and out of the motion counts. Velocity,
    acceleration and torque are their values at the samples. Jerk is the finite
    difference of the sampled acceleration over one step, (alpha_{k+1} - alpha_k) / h,
    reported at the step's midpoint: the mean jerk over the step. For a smooth plan
    (the quintic joint spline) its peak is never above the analytic one and at most
    h/2 max|snap| below it (3h/2 for a peak at an end of the plan that falls between
    samples); where the acceleration jumps (the LSPB blends of the
    cartesian mode, the grid points of a TOPP-RA timing) the jerk is impulsive and
    this is the jump over h, which is what a servo stepping at h is commanded.
    Between samples a smooth quantity f can exceed its sampled peak by at most
    h^2/8 max|f''| (for the paper's star, relative 1e-5 or less).

Plans (the ``plan`` argument)
    :class:`~components.joint_spline.JointPlan`; :class:`~components.cartesian.CartesianPlan`
    (joints by IK of the LSPB motion, eqs. 7-10, as the cartesian mode); a
    :class:`~components.closed_loop.Reference` (as its mode); any object with
    ``sample(times) -> theta, omega, alpha`` arrays (N, 3), such as
    :class:`~components.time_optimal.TimeOptimalPlan`; or with ``evaluate(t)`` returning
    theta, omega, alpha first (sampled one call at a time). Each needs ``t_start``
    and ``t_end`` (s), except a Reference, which takes them from its plans.

Segments
    A peak's segment is the 0-based index i of the Cartesian segment (waypoint i to
    i + 1) whose time span holds it, from the segment start times: a CartesianPlan's
    or Reference's ``starts`` (in combined mode the joint plan's ``segment_starts`` if
    it has them, as a time-optimal plan does), a plan's ``segment_starts``, or the
    ``segment_starts`` argument; without any it is -1.

"No limit" is ``math.inf``; a value >= 1e30 (:data:`UNLIMITED`, the FMU layer's
default) is stored as inf.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from . import batch
from .cartesian import CartesianPlan, lspb
from .closed_loop import Reference
from .joint_spline import JointPlan
from .parameters import ParameterError, RobotParameters

QUANTITIES = ("velocity", "acceleration", "jerk", "torque")
"""The limited quantities, in the order of :class:`JointLimits`' fields."""
UNITS = {"velocity": "rad/s", "acceleration": "rad/s^2", "jerk": "rad/s^3", "torque": "N*m"}
POLICIES = ("check", "scale")
"""What :func:`enforce_limits` does with a plan outside its limits: raise, or slow it down."""
SAMPLE_TIME = 5e-4
"""Default sampling step of a plan's check, s: the co-simulation step of the paper's run."""
UNLIMITED = 1e30
"""A limit at or above this (the FMU layer's "no limit" default) is stored as math.inf."""

_INF3 = (math.inf, math.inf, math.inf)


def _per_joint(name: str, value) -> tuple:
    """Three limits from one number (every joint) or three; each > 0, inf or >= 1e30 for none."""
    if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
        value = (value,) * 3
    try:
        values = tuple(value)
    except TypeError:
        raise ParameterError(f"{name}={value!r} must be one number or three (joints 1-3)") from None
    if len(values) != 3:
        raise ParameterError(f"{name}={value!r} must be one number or three (joints 1-3), got {len(values)}")
    out = []
    for joint, v in enumerate(values, start=1):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise ParameterError(f"{name} of joint {joint} = {v!r} must be a real number")
        v = float(v)
        if math.isnan(v) or v <= 0.0:
            raise ParameterError(f"{name} of joint {joint} = {v!r} must be > 0 (inf or >= 1e30: no limit)")
        out.append(math.inf if v >= UNLIMITED else v)
    return tuple(out)


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits (joints 1-3); each field takes one number (all joints) or three.

    Defaults are "no limit" (math.inf). Torque limits bound |tau| from the inverse
    dynamics with the payload; holding the robot still takes about 0.5-0.85 N*m on
    the paper's star (the holding torque), so a torque limit below that cannot be met.
    """

    max_velocity: tuple = _INF3      #: |omega| per joint, rad/s
    max_acceleration: tuple = _INF3  #: |alpha| per joint, rad/s^2
    max_jerk: tuple = _INF3          #: |d alpha / dt| per joint, rad/s^3 (see the module notes)
    max_torque: tuple = _INF3        #: |tau| per joint, N*m

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _per_joint(f.name, getattr(self, f.name)))

    def of(self, quantity: str) -> tuple:
        """The three limits of a quantity ("velocity", "acceleration", "jerk" or "torque")."""
        if quantity not in QUANTITIES:
            raise ParameterError(f"quantity={quantity!r} must be one of {list(QUANTITIES)}")
        return getattr(self, f"max_{quantity}")

    @property
    def unlimited(self) -> bool:
        """True when no limit is set (every field inf)."""
        return all(math.isinf(v) for q in QUANTITIES for v in self.of(q))


@dataclass(frozen=True)
class Peak:
    """The largest |value| of a quantity of one joint over a plan's samples."""

    value: float   #: the peak magnitude, in the quantity's unit (UNITS)
    time: float    #: s, when it happens (the step midpoint for jerk)
    segment: int   #: 0-based Cartesian segment (waypoint i to i + 1) holding it; -1 if unknown


@dataclass(frozen=True)
class Violation:
    """A quantity of one joint whose peak exceeds its limit."""

    quantity: str
    joint: int     #: 1-3, as in the paper
    peak: Peak
    limit: float

    @property
    def ratio(self) -> float:
        """peak / limit (> 1)."""
        return self.peak.value / self.limit

    def message(self) -> str:
        unit = UNITS[self.quantity]
        where = f"segment {self.peak.segment}" if self.peak.segment >= 0 else "segment unknown"
        return (f"joint {self.joint} {self.quantity} peak {self.peak.value:.6g} {unit} at t = {self.peak.time:.6g} s "
                f"({where}) exceeds max_{self.quantity} = {self.limit:.6g} {unit}")


class LimitError(ParameterError):
    """A plan exceeds a joint limit. The message names the worst one; ``violations`` lists all.

    Attributes ``quantity``, ``joint`` (1-3), ``peak`` (:class:`Peak`) and ``limit`` are
    those of the worst violation (largest peak / limit).
    """

    def __init__(self, violations, message: str | None = None):
        self.violations = tuple(violations)
        worst = self.violations[0]
        self.quantity, self.joint, self.peak, self.limit = worst.quantity, worst.joint, worst.peak, worst.limit
        if message is None:
            message = worst.message()
            if len(self.violations) > 1:
                others = "; ".join(f"joint {v.joint} {v.quantity} {v.peak.value:.4g} > {v.limit:.4g}"
                                   for v in self.violations[1:])
                message += f" (and {len(self.violations) - 1} more: {others})"
        super().__init__(message)


@dataclass(frozen=True)
class PlanPeaks:
    """Peak of each quantity per joint over a plan's samples (see the module notes)."""

    velocity: tuple       #: 3 Peak, rad/s
    acceleration: tuple   #: 3 Peak, rad/s^2
    jerk: tuple           #: 3 Peak, rad/s^3 (finite difference of the sampled acceleration)
    torque: tuple         #: 3 Peak, N*m (inverse dynamics with the payload)
    sample_time: float    #: the sampling step h, s

    def of(self, quantity: str) -> tuple:
        """The three peaks of a quantity."""
        if quantity not in QUANTITIES:
            raise ParameterError(f"quantity={quantity!r} must be one of {list(QUANTITIES)}")
        return getattr(self, quantity)

    def values(self, quantity: str) -> np.ndarray:
        """The three peak values of a quantity, shape (3,)."""
        return np.array([p.value for p in self.of(quantity)])

    def violations(self, limits: JointLimits, quantities=QUANTITIES) -> tuple:
        """The peaks above their limits, worst (largest peak / limit) first."""
        found = [Violation(q, j + 1, peak, limit)
                 for q in quantities for j, (peak, limit) in enumerate(zip(self.of(q), limits.of(q)))
                 if peak.value > limit]
        return tuple(sorted(found, key=lambda v: -v.ratio))

    def summary(self) -> str:
        """One line per quantity: the three peaks with time and segment."""
        return "\n".join(
            f"{q:>12}: " + ", ".join(f"{p.value:.4g} {UNITS[q]} (t={p.time:.4g} s, seg {p.segment})"
                                     for p in self.of(q)) for q in QUANTITIES)


@dataclass(frozen=True)
class ScaledPlan:
    """A plan meeting its limits, the uniform slowing factor applied to it and its peaks.

    ``factor`` k >= 1: the plan runs k times longer than the one asked for (speeds 1/k,
    accelerations 1/k^2); 1.0 when it already met its limits.
    """

    plan: object
    factor: float
    peaks: PlanPeaks


def sample_times(t_start: float, t_end: float, sample_time: float = SAMPLE_TIME) -> np.ndarray:
    """t_k = t_start + k h for k = -1 .. n + 1, n = ceil((t_end - t_start) / h), s."""
    h = _check_step(sample_time)
    n = max(int(math.ceil((t_end - t_start) / h - 1e-9)), 0)
    return t_start + h * np.arange(-1, n + 2)


def _check_step(sample_time) -> float:
    if isinstance(sample_time, bool) or not isinstance(sample_time, (int, float)) or not (
            math.isfinite(sample_time) and sample_time > 0.0):
        raise ParameterError(f"sample_time={sample_time!r} must be a finite number of seconds > 0")
    return float(sample_time)


def _span(plan):
    if isinstance(plan, Reference):
        plan = plan.joint if plan.mode == "combined" else plan.cartesian
    return float(plan.t_start), float(plan.t_end)


def _cartesian_states(plan: CartesianPlan, times):
    """CartesianPlan.evaluate at many times: positions (m), velocities (m/s), accelerations (m/s^2)."""
    i = np.clip(np.searchsorted(plan.starts, times, side="right") - 1, 0, len(plan.durations) - 1)
    T = plan.durations[i]
    s = (times - plan.starts[i]) / T
    lam, dlam, ddlam = lspb(s, plan.blend_fractions[i])
    a, b = plan.waypoints[i], plan.waypoints[i + 1]
    delta = b - a
    inside = ((s > 0.0) & (s < 1.0))[:, None]    # outside a segment: at its waypoint, at rest
    p = np.where(inside, a + lam[:, None] * delta, np.where((s <= 0.0)[:, None], a, b))
    v = np.where(inside, (dlam / T)[:, None] * delta, 0.0)
    acc = np.where(inside, (ddlam / T ** 2)[:, None] * delta, 0.0)
    return p, v, acc


def _joint_plan_motion(plan: JointPlan, times):
    """JointPlan.evaluate at many times (held at rest outside the plan): theta, omega, alpha (N, 3)."""
    inside = (times > plan.times[0]) & (times < plan.times[-1])
    theta = np.where((times <= plan.times[0])[:, None], plan.samples[0], plan.samples[-1])
    out = [theta] + [np.zeros((len(times), 3)) for _ in range(2)]
    for order in range(3):
        out[order][inside] = plan.derivatives(times[inside], order)
    return tuple(out)


def sample_motion(params: RobotParameters, plan, times):
    """theta (rad), omega (rad/s), alpha (rad/s^2) of a plan at times (s), each (len(times), 3)."""
    times = np.asarray(times, dtype=float)
    if isinstance(plan, Reference):
        plan = plan.joint if plan.mode == "combined" else plan.cartesian
    if isinstance(plan, CartesianPlan):
        return batch.joint_motion(params, *_cartesian_states(plan, times))
    if isinstance(plan, JointPlan):
        return _joint_plan_motion(plan, times)
    if hasattr(plan, "sample"):
        return plan.sample(times)
    if hasattr(plan, "evaluate"):
        rows = [plan.evaluate(float(t))[:3] for t in times]
        return tuple(np.array([r[k] for r in rows], dtype=float) for k in range(3))
    raise ParameterError(f"cannot sample a plan of type {type(plan).__name__}: it needs evaluate(t) or sample(times)")


def segment_starts_of(plan):
    """The plan's Cartesian segment start times (s), or None (see the module notes)."""
    if isinstance(plan, Reference):
        own = getattr(plan.joint, "segment_starts", None) if plan.mode == "combined" else None
        return plan.cartesian.starts if own is None else own
    if isinstance(plan, CartesianPlan):
        return plan.starts
    return getattr(plan, "segment_starts", None)


def _segments(times, starts):
    if starts is None:
        return np.full(len(times), -1)
    starts = np.asarray(starts, dtype=float)
    return np.clip(np.searchsorted(starts, times, side="right") - 1, 0, max(len(starts) - 2, 0))


def _peaks(values, times, starts) -> tuple:
    k = np.argmax(np.abs(values), axis=0)
    seg = _segments(times[k], starts)
    return tuple(Peak(float(abs(values[k[j], j])), float(times[k[j]]), int(seg[j])) for j in range(3))


def measure_peaks(params: RobotParameters, plan, sample_time: float = SAMPLE_TIME,
                  segment_starts=None) -> PlanPeaks:
    """Peak |velocity|, |acceleration|, |jerk| and |torque| of each joint over the plan's samples.

    Sampling, jerk and segments as in the module notes; torque by the inverse
    dynamics of the sampled motion with ``params`` (payload included).
    """
    h = _check_step(sample_time)
    times = sample_times(*_span(plan), h)
    theta, omega, alpha = sample_motion(params, plan, times)
    starts = segment_starts_of(plan) if segment_starts is None else segment_starts
    torque = batch.inverse_dynamics(params, theta, omega, alpha)
    jerk = np.diff(alpha, axis=0) / h
    return PlanPeaks(_peaks(omega, times, starts), _peaks(alpha, times, starts),
                     _peaks(jerk, times[:-1] + 0.5 * h, starts), _peaks(torque, times, starts), h)


def check_limits(params: RobotParameters, plan, limits: JointLimits, sample_time: float = SAMPLE_TIME,
                 quantities=QUANTITIES, segment_starts=None) -> PlanPeaks:
    """The plan's peaks; raises LimitError naming the worst quantity of ``quantities`` above its limit."""
    peaks = measure_peaks(params, plan, sample_time, segment_starts)
    found = peaks.violations(limits, quantities)
    if found:
        raise LimitError(found)
    return peaks


def time_scaled(plan, factor: float):
    """The plan run ``factor`` (k) times slower from the same start: q_k(t) = q(t0 + (t - t0) / k).

    * CartesianPlan: replanned with speed v/k and acceleration a/k^2. This is exact:
      T_p = v/a and T_i scale by k, L_p = a T_p^2 / 2 and s_p = T_p / T_i do not, so
      lambda(s) is unchanged (eqs. 25-27), in the cruise and the triangular case alike.
    * JointPlan: the quintic spline through the same samples at times t0 + k (t_i - t0).
      The end conditions set derivatives to zero, which scaling keeps, so this is the
      time-scaled spline (up to round-off): velocity 1/k, acceleration 1/k^2, jerk 1/k^3.
    * Reference: both of its plans scaled, same mode and feedforward.
    """
    if isinstance(factor, bool) or not isinstance(factor, (int, float)) or not (
            math.isfinite(factor) and factor > 0.0):
        raise ParameterError(f"time scale factor={factor!r} must be a finite number > 0")
    k = float(factor)
    if isinstance(plan, CartesianPlan):
        return CartesianPlan.plan(plan.waypoints, plan.speed / k, plan.accel / k ** 2, plan.t_start)
    if isinstance(plan, JointPlan):
        t0 = plan.times[0]
        return JointPlan.from_samples(t0 + k * (plan.times - t0), plan.samples, plan.ends)
    if isinstance(plan, Reference):
        joint = None if plan.joint is None else time_scaled(plan.joint, k)
        return Reference(plan.params, time_scaled(plan.cartesian, k), joint, plan.mode, plan.feedforward)
    raise ParameterError(f"cannot time-scale a plan of type {type(plan).__name__}")


def _scaled_starts(starts, t0: float, k: float):
    return None if starts is None else t0 + k * (np.asarray(starts, float) - t0)


def _check_holding_torque(params, plan, limits, times, starts) -> None:
    """Slowing tends to the holding torque G(theta); a limit below it on the path cannot be met."""
    theta, _, _ = sample_motion(params, plan, times)
    hold = batch.inverse_dynamics(params, theta, np.zeros_like(theta), np.zeros_like(theta))
    peaks = _peaks(hold, times, starts)
    found = [Violation("torque", j + 1, peaks[j], limits.max_torque[j]) for j in range(3)
             if peaks[j].value > limits.max_torque[j]]
    if found:
        found.sort(key=lambda v: -v.ratio)
        v = found[0]
        raise LimitError(found, f"joint {v.joint} holding torque {v.peak.value:.6g} N*m at t = {v.peak.time:.6g} s "
                                f"(segment {v.peak.segment}) exceeds max_torque = {v.limit:.6g} N*m: "
                                f"no slowing can meet it")


def scale_to_limits(params: RobotParameters, plan, limits: JointLimits, sample_time: float = SAMPLE_TIME,
                    rtol: float = 1e-4, quantities=QUANTITIES, segment_starts=None) -> ScaledPlan:
    """Slow the plan uniformly (:func:`time_scaled`) by the smallest factor k >= 1 that meets the limits.

    k is found by bracketing (doubling) and bisection on the sampled check
    (:func:`check_limits`) to a relative tolerance ``rtol``: the returned k meets the
    limits and k / (1 + rtol) does not (or k = 1). The check is monotone in k:
    velocity scales as 1/k and acceleration as 1/k^2; jerk as 1/k^3 (smooth plans)
    or 1/k^2 (at an acceleration jump); and at each point of the path the torque
    is G(theta) + D / k^2 (D: the velocity and acceleration terms, eq. 13), so the
    set of 1/k^2 meeting |tau| <= limit is an interval that holds 0 exactly when
    the holding torque G meets the limit. A torque limit below the holding torque
    on the path raises LimitError at once; so does a factor above 2^30.
    """
    h = _check_step(sample_time)
    if not (isinstance(rtol, float) and 0.0 < rtol < 1.0):
        raise ParameterError(f"rtol={rtol!r} must be a float in (0, 1)")
    starts = segment_starts_of(plan) if segment_starts is None else segment_starts
    t0, t1 = _span(plan)
    peaks = measure_peaks(params, plan, h, starts)
    found = peaks.violations(limits, quantities)
    if not found:
        return ScaledPlan(plan, 1.0, peaks)
    if "torque" in quantities:
        _check_holding_torque(params, plan, limits, sample_times(t0, t1, h), starts)

    def attempt(k):
        scaled = time_scaled(plan, k)
        p = measure_peaks(params, scaled, h, _scaled_starts(starts, t0, k))
        return scaled, p, not p.violations(limits, quantities)

    power = {"velocity": 1.0, "acceleration": 0.5, "jerk": 1.0 / 3.0, "torque": 0.5}
    lo, hi = 1.0, max(max(v.ratio ** power[v.quantity] for v in found), 1.0 + rtol)
    best = attempt(hi)
    while not best[2]:
        lo, hi = hi, 2.0 * hi
        if hi > 2.0 ** 30:
            raise LimitError(found, found[0].message() + ": no slowing factor up to 2^30 meets the limits")
        best = attempt(hi)
    while hi / lo > 1.0 + rtol:
        mid = math.sqrt(lo * hi)
        trial = attempt(mid)
        if trial[2]:
            hi, best = mid, trial
        else:
            lo = mid
    return ScaledPlan(best[0], hi, best[1])


def enforce_limits(params: RobotParameters, plan, limits: JointLimits, policy: str = "check",
                   sample_time: float = SAMPLE_TIME, quantities=QUANTITIES, segment_starts=None) -> ScaledPlan:
    """The planner's hook: ``policy="check"`` raises LimitError when a limit is exceeded,
    ``"scale"`` slows the plan until every limit holds (:func:`scale_to_limits`)."""
    if policy not in POLICIES:
        raise ParameterError(f"limits={policy!r} must be one of {list(POLICIES)}")
    if policy == "scale":
        return scale_to_limits(params, plan, limits, sample_time, quantities=quantities,
                               segment_starts=segment_starts)
    return ScaledPlan(plan, 1.0, check_limits(params, plan, limits, sample_time, quantities, segment_starts))
