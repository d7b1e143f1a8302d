"""Joint limits: validation, peaks of a plan, the named error, uniform slowing, path tolerance."""
import math

import numpy as np
import pytest

from components import batch
from components.cartesian import CartesianPlan, star_waypoints
from components.closed_loop import Reference
from components.dynamics import holding_torque, inverse_dynamics
from components.joint_spline import JointPlan, path_deviation
from components.limits import (JointLimits, LimitError, check_limits, enforce_limits, measure_peaks,
                               sample_motion, scale_to_limits, time_scaled)
from components.parameters import ParameterError, RobotParameters
from components.path_tolerance import max_path_deviation, samples_for_tolerance
from components.plant import ScalarModel

P = RobotParameters(payload=0.1)
H = 5e-4


@pytest.fixture(scope="module")
def star():
    cart = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
    return cart, JointPlan.from_cartesian(P, cart, 10)


def _dense(joint: JointPlan, k: float = 1.0, torque: bool = True):
    """Independent evaluation of the plan slowed by k on a grid 5 times finer than the check's 0.5 ms
    (holding its samples) and the end: scipy spline derivatives scaled by 1/k^order, torque from the
    inverse dynamics (batch, checked against the per-pose function below)."""
    t0, duration = joint.t_start, joint.t_end - joint.t_start
    slow = np.append(t0 + H / 5 * np.arange(int(k * duration / (H / 5)) + 1), t0 + k * duration)
    t = np.minimum(t0 + (slow - t0) / k, joint.t_end)
    theta, w, a, j = (joint.spline(t, nu=order) / k ** order for order in range(4))
    out = {"time": joint.t_start + k * (t - joint.t_start), "theta": theta, "velocity": w, "acceleration": a,
           "jerk": j, "snap": joint.spline(t, nu=4) / k ** 4}
    if torque:
        out["torque"] = batch.inverse_dynamics(P, theta, w, a)
    return out


# --- JointLimits -------------------------------------------------------------------------------

def test_limits_default_to_none_and_broadcast():
    assert JointLimits().unlimited and JointLimits().max_torque == (math.inf,) * 3
    lim = JointLimits(max_velocity=2, max_torque=(1.0, 1.5, 1e30))
    assert lim.max_velocity == (2.0, 2.0, 2.0) and lim.max_torque == (1.0, 1.5, math.inf)
    assert not lim.unlimited and lim.of("torque") == lim.max_torque


@pytest.mark.parametrize("kwargs,match", [
    ({"max_velocity": (1.0, -2.0, 3.0)}, r"max_velocity of joint 2 = -2.0 must be > 0"),
    ({"max_acceleration": (1.0, 2.0, float("nan"))}, r"max_acceleration of joint 3 = nan"),
    ({"max_jerk": 0.0}, r"max_jerk of joint 1 = 0.0"),
    ({"max_torque": (1.0, True, 2.0)}, r"max_torque of joint 2 = True must be a real number"),
    ({"max_torque": (1.0, 2.0)}, r"max_torque=\(1.0, 2.0\) must be one number or three"),
])
def test_bad_limits_name_field_joint_and_value(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        JointLimits(**kwargs)


# --- the vectorised model equals the per-pose one ------------------------------------------------

def test_batch_kinematics_and_dynamics_equal_the_per_pose_functions(star):
    cart, _ = star
    rng = np.random.default_rng(11)
    times = rng.uniform(0.0, cart.t_end, 40)
    states = [cart.evaluate(t) for t in times]
    theta, omega, alpha = batch.joint_motion(P, *(np.array([s[k] for s in states]) for k in range(3)))
    model = ScalarModel(P)
    for k, s in enumerate(states):
        expected = model.joint_motion(*s)
        for got, want in zip((theta[k], omega[k], alpha[k]), expected):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    w, a = rng.normal(0, 2, (40, 3)), rng.normal(0, 20, (40, 3))
    tau = batch.inverse_dynamics(P, theta, w, a)
    for k in range(40):
        np.testing.assert_allclose(tau[k], inverse_dynamics(P, theta[k], w[k], a[k]), rtol=1e-12, atol=1e-12)


def test_sampling_a_cartesian_plan_is_the_reference_in_cartesian_mode(star):
    cart, _ = star
    ref = Reference(P, cart, None, "cartesian")
    times = np.concatenate((np.random.default_rng(12).uniform(-0.5, cart.t_end + 0.5, 60), cart.starts))
    theta, omega, alpha = sample_motion(P, ref, times)
    for k, t in enumerate(times):
        r = ref(t)
        np.testing.assert_allclose(np.concatenate((theta[k], omega[k], alpha[k])),
                                   np.concatenate((r.theta, r.omega, r.alpha)), atol=1e-12)


# --- peaks --------------------------------------------------------------------------------------

def test_peaks_agree_with_a_dense_independent_evaluation(star):
    cart, joint = star
    peaks = measure_peaks(P, joint, H, segment_starts=cart.starts)
    dense = _dense(joint)
    for q in ("velocity", "acceleration", "torque"):
        true_peak = np.max(np.abs(dense[q]), axis=0)
        got = peaks.values(q)
        assert np.all(got <= true_peak * (1 + 1e-12))
        np.testing.assert_allclose(got, true_peak, rtol=1e-4)      # the sampling error, h^2/8 |f''|
    # jerk: the mean over one step; at most h/2 max|snap| below the analytic peak inside the
    # plan, 3h/2 where the peak is at the plan's end between two samples (joints 1-2 here)
    true_jerk = np.max(np.abs(dense["jerk"]), axis=0)
    got = peaks.values("jerk")
    assert np.all(got <= true_jerk * (1 + 1e-9))
    at_end = np.argmax(np.abs(dense["jerk"]), axis=0) == len(dense["time"]) - 1
    slack = np.where(at_end, 1.5, 0.5) * H * np.max(np.abs(dense["snap"]), axis=0)
    assert np.all(got >= true_jerk - slack - 1e-9)
    for q in ("velocity", "acceleration", "torque"):   # the value at the reported time, and its segment
        for j, peak in enumerate(peaks.of(q)):
            theta, w, a, _ = joint.evaluate(peak.time)
            value = {"velocity": w, "acceleration": a, "torque": inverse_dynamics(P, theta, w, a)}[q][j]
            assert abs(value) == pytest.approx(peak.value, rel=1e-12)
            assert cart.starts[peak.segment] <= peak.time < cart.starts[peak.segment + 1]


def test_torque_peak_includes_the_payload(star):
    cart, _ = star
    light, heavy = RobotParameters(payload=0.0), RobotParameters(payload=0.5)
    joint = JointPlan.from_cartesian(light, cart, 10)
    for params in (light, heavy):
        peak = measure_peaks(params, joint, H).torque[0]
        theta, w, a, _ = joint.evaluate(peak.time)
        assert peak.value == pytest.approx(abs(inverse_dynamics(params, theta, w, a)[0]), rel=1e-12)
    assert measure_peaks(heavy, joint, H).torque[0].value > measure_peaks(light, joint, H).torque[0].value


# --- check ---------------------------------------------------------------------------------------

def _limits_between(dense_peaks: np.ndarray):
    """A limit below the largest joint's peak and above the other two."""
    order = np.argsort(dense_peaks)
    return 0.5 * (dense_peaks[order[-1]] + dense_peaks[order[-2]]), int(order[-1]) + 1


def test_a_plan_inside_the_limits_passes_and_one_outside_names_the_peak(star):
    cart, joint = star
    dense = _dense(joint)
    peak = {q: np.max(np.abs(dense[q]), axis=0) for q in ("velocity", "acceleration", "jerk", "torque")}
    roomy = JointLimits(*(1.01 * peak[q] for q in ("velocity", "acceleration", "jerk", "torque")))
    check_limits(P, joint, roomy, H, segment_starts=cart.starts)
    check_limits(P, Reference(P, cart, joint, "combined"), roomy, H)
    limit, joint_no = _limits_between(peak["acceleration"])
    tight = JointLimits(*(1.01 * peak[q] for q in ("velocity",)), max_acceleration=limit)
    with pytest.raises(LimitError, match=rf"joint {joint_no} acceleration peak .* exceeds max_acceleration") as err:
        check_limits(P, joint, tight, H, segment_starts=cart.starts)
    e = err.value
    assert (e.quantity, e.joint, e.limit) == ("acceleration", joint_no, limit)
    assert e.peak.value == pytest.approx(peak["acceleration"][joint_no - 1], rel=1e-4)
    assert cart.starts[e.peak.segment] <= e.peak.time < cart.starts[e.peak.segment + 1]
    assert isinstance(e, ParameterError) and len(e.violations) == 1


def test_scale_meets_the_limits_at_the_reported_factor(star):
    cart, joint = star
    dense = _dense(joint, torque=False)
    peak_a = np.max(np.abs(dense["acceleration"]), axis=0)
    limit, _ = _limits_between(peak_a)
    limits = JointLimits(max_acceleration=limit)
    out = scale_to_limits(P, joint, limits, H, rtol=1e-5, segment_starts=cart.starts)
    # acceleration scales exactly as 1/k^2: k = sqrt(peak / limit)
    assert out.factor == pytest.approx(math.sqrt(peak_a.max() / limit), rel=2e-5)
    assert out.plan.t_end - out.plan.t_start == pytest.approx(out.factor * (joint.t_end - joint.t_start), rel=1e-12)
    slowed = _dense(joint, out.factor, torque=False)
    assert np.max(np.abs(slowed["acceleration"])) <= limit * (1 + 1e-4)
    assert np.max(np.abs(_dense(joint, out.factor * (1 - 1e-3), torque=False)["acceleration"])) > limit
    check_limits(P, out.plan, limits, H)
    with pytest.raises(LimitError):
        enforce_limits(P, joint, limits, "check")


def test_scale_to_a_torque_limit_on_a_fast_plan():
    cart = CartesianPlan.plan(star_waypoints(), 0.5, 8.0)
    joint = JointPlan.from_cartesian(P, cart, 10)
    dense = _dense(joint)
    hold = np.max(np.abs(batch.inverse_dynamics(P, dense["theta"], 0 * dense["theta"], 0 * dense["theta"])))
    peak = np.max(np.abs(dense["torque"]))
    assert peak > 1.2 * hold      # the dynamic part matters on this plan
    limit = 0.5 * (hold + peak)
    out = scale_to_limits(P, joint, JointLimits(max_torque=limit), H, rtol=1e-5)
    assert out.factor > 1.0 and out.peaks.values("torque").max() <= limit
    # independently, tau = G + D / k^2 along the slowed plan: within the limit, and not at a faster one
    assert np.max(np.abs(_dense(joint, out.factor)["torque"])) <= limit * (1 + 1e-4)
    assert np.max(np.abs(_dense(joint, out.factor * (1 - 1e-3))["torque"])) > limit


def test_torque_limit_below_the_holding_torque_cannot_be_met_by_slowing(star):
    cart, joint = star
    theta = joint.derivatives(np.linspace(joint.t_start, joint.t_end, 2001))
    hold = max(np.max(np.abs(holding_torque(P, th))) for th in theta[::20])
    with pytest.raises(LimitError, match="holding torque .* no slowing can meet it"):
        scale_to_limits(P, joint, JointLimits(max_torque=0.95 * hold), H)


def test_time_scaled_plans_are_exact_time_scalings(star):
    cart, joint = star
    k = 1.7
    slow = time_scaled(cart, k)
    np.testing.assert_allclose(slow.durations, k * cart.durations, rtol=1e-14)
    np.testing.assert_allclose(slow.blend_fractions, cart.blend_fractions, rtol=1e-14)
    for t in np.random.default_rng(13).uniform(0, cart.t_end, 20):
        for order, (a, b) in enumerate(zip(slow.evaluate(k * t), cart.evaluate(t))):
            np.testing.assert_allclose(a, b / k ** order, atol=1e-12)
    slow_joint = time_scaled(joint, k)
    slow_ref = time_scaled(Reference(P, cart, joint, "combined", "gravity"), k)
    assert (slow_ref.mode, slow_ref.feedforward) == ("combined", "gravity")
    assert slow_ref.cartesian.t_end == pytest.approx(k * cart.t_end, rel=1e-14)
    np.testing.assert_array_equal(slow_ref.joint.times, slow_joint.times)
    t = np.linspace(joint.t_start, joint.t_end, 777)
    for order in range(4):
        np.testing.assert_allclose(slow_joint.derivatives(k * t, order), joint.derivatives(t, order) / k ** order,
                                   atol=1e-9 * 10 ** order)


def test_cartesian_mode_jerk_is_the_acceleration_jump_and_scales_as_one_over_k_squared(star):
    cart, joint = star
    ref = Reference(P, cart, None, "cartesian")
    peaks = measure_peaks(P, ref, H)
    # the LSPB blend jumps: alpha goes from 0 to Jx^-1 a at the start of segment 0 (t_start, at rest)
    jump = np.abs(ScalarModel(P).joint_motion(cart.waypoints[0], [0, 0, 0], cart.evaluate(1e-9)[2])[2])
    assert np.all(peaks.values("jerk") >= 0.99 * np.array(jump) / H)
    limit = 0.5 * peaks.values("jerk").max()
    out = scale_to_limits(P, ref, JointLimits(max_jerk=limit), H, rtol=1e-5)
    assert out.factor == pytest.approx(math.sqrt(2.0), rel=0.02)       # not 2^(1/3): the jumps dominate
    assert out.plan.mode == "cartesian" and out.peaks.values("jerk").max() <= limit


def test_bad_policy_and_unknown_plan_are_named(star):
    _, joint = star
    with pytest.raises(ParameterError, match="limits='clip' must be one of"):
        enforce_limits(P, joint, JointLimits(), "clip")
    odd = type("Odd", (), {"t_start": 0.0, "t_end": 1.0})()
    with pytest.raises(ParameterError, match="cannot sample a plan of type Odd"):
        measure_peaks(P, odd)


def test_parameter_derivatives_are_the_spline_derivatives_up_to_the_ends(star):
    cart, _ = star
    joint = JointPlan.from_cartesian(P, cart, 10, "paper")     # theta' is not zero at the ends
    s = np.concatenate(([joint.t_start, joint.t_end], np.random.default_rng(14).uniform(0, cart.t_end, 30)))
    for x in s:
        np.testing.assert_allclose(joint.parameter_derivatives(x),
                                   [joint.spline(x, nu=k) for k in range(4)], rtol=1e-9, atol=1e-9)
    assert np.any(joint.parameter_derivatives(joint.t_end)[1] != 0.0)
    assert not np.any(joint.evaluate(joint.t_end)[1])          # evaluate holds at rest there


# --- path tolerance ------------------------------------------------------------------------------

def test_refined_deviation_is_the_dense_maximum(star):
    cart, joint = star
    refined, when = max_path_deviation(P, joint, cart.waypoints)
    coarse = path_deviation(P, joint, cart.waypoints)
    dense = path_deviation(P, joint, cart.waypoints, samples_per_interval=2000)
    assert coarse <= dense <= refined
    assert refined == pytest.approx(dense, abs=1e-10)
    assert refined - coarse > 1e-7       # 20 per interval misses the top by 0.45 um at n = 10
    assert cart.starts[0] <= when <= cart.t_end


@pytest.mark.parametrize("tolerance", [1e-4, 2.5e-5])
def test_path_tolerance_picks_the_smallest_sample_count(star, tolerance):
    cart, _ = star
    choice = samples_for_tolerance(P, cart, tolerance)
    n = choice.samples_per_segment

    def dense(m):
        return path_deviation(P, JointPlan.from_cartesian(P, cart, m), cart.waypoints, samples_per_interval=400)

    assert dense(n) <= choice.deviation <= tolerance
    assert dense(n - 1) > tolerance
    assert choice.plan.times.shape == (10 * n + 1,)


def test_path_tolerance_errors(star):
    cart, _ = star
    with pytest.raises(ParameterError, match="path_tolerance=0.0"):
        samples_for_tolerance(P, cart, 0.0)
    with pytest.raises(ParameterError, match="not met with up to 4 samples"):
        samples_for_tolerance(P, cart, 1e-6, max_samples=4)
