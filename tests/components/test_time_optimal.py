"""Time-optimal timing (TOPP-RA) of the combined method's joint spline."""
import math
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("toppra")

from components import batch  # noqa: E402
from components.cartesian import CartesianPlan, star_waypoints  # noqa: E402
from components.closed_loop import Reference  # noqa: E402
from components.dynamics import inverse_dynamics  # noqa: E402
from components.joint_spline import JointPlan  # noqa: E402
from components.limits import JointLimits, check_limits, measure_peaks  # noqa: E402
from components.parameters import ParameterError, RobotParameters  # noqa: E402
from components.time_optimal import ENFORCED, PathGeometry, torque_constraint, check_timing, time_optimal_plan  # noqa: E402

P = RobotParameters(payload=0.1)
LIMITS = JointLimits(max_velocity=2.0, max_acceleration=20.0, max_jerk=1e4, max_torque=1.2)


@pytest.fixture(scope="module")
def star():
    cart = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
    joint = JointPlan.from_cartesian(P, cart, 10)
    return cart, joint, time_optimal_plan(P, joint, LIMITS, segment_starts=cart.starts)


def _fine(plan, step=5e-5):
    """The plan through its own evaluate() on a grid 10 times finer than the 0.5 ms step, and the end."""
    t = np.append(plan.t_start + step * np.arange(int((plan.t_end - plan.t_start) / step) + 1), plan.t_end)
    rows = [plan.evaluate(x) for x in t]
    return t, *(np.array([r[k] for r in rows]) for k in range(4))


def test_every_limit_holds_along_the_result(star):
    _, _, plan = star
    t, theta, omega, alpha, _ = _fine(plan)
    tau = batch.inverse_dynamics(P, theta, omega, alpha)
    for q, values in (("velocity", omega), ("acceleration", alpha), ("torque", tau)):
        assert np.all(np.max(np.abs(values), axis=0) <= np.array(LIMITS.of(q))), q
    k = np.argmax(np.max(np.abs(tau), axis=1))     # the batch torque is the per-pose inverse dynamics
    np.testing.assert_allclose(tau[k], inverse_dynamics(P, theta[k], omega[k], alpha[k]), rtol=1e-12)
    check_limits(P, plan, LIMITS, quantities=ENFORCED)


def test_rates_are_the_time_derivatives_of_the_angles(star):
    _, _, plan = star
    t, theta, omega, alpha, _ = _fine(plan, step=2e-5)
    h = t[1] - t[0]
    interior = slice(1, -2)
    np.testing.assert_allclose((theta[2:-1] - theta[:-3]) / (2 * h), omega[interior], atol=2e-4)
    # alpha jumps at the grid points: away from them the velocity change over a step is the mean alpha
    smooth = np.searchsorted(plan.stage_times, t[:-2], side="right") == np.searchsorted(plan.stage_times, t[1:-1])
    np.testing.assert_allclose((np.diff(omega[:-1], axis=0) / h)[smooth], (0.5 * (alpha[1:-1] + alpha[:-2]))[smooth],
                               rtol=1e-3, atol=5e-3)
    jump = np.max(np.abs(np.diff(alpha, axis=0)), axis=0)
    assert np.all(jump > 0.1)       # the acceleration is piecewise smooth: TOPP-RA's jerk is impulsive


def test_same_geometric_path_at_matched_parameter(star):
    _, joint, plan = star
    t = np.random.default_rng(21).uniform(plan.t_start, plan.t_end, 500)
    s, sd, _ = plan.path_state(t)
    theta = np.array([plan.evaluate(x)[0] for x in t])
    np.testing.assert_allclose(theta, joint.spline(s), atol=1e-9)
    order = np.argsort(t)
    assert np.all(np.diff(s[order]) >= 0.0) and np.all(sd >= 0.0)
    s_end, sd_end, _ = plan.path_state([plan.t_start, plan.t_end])
    np.testing.assert_allclose(s_end, [joint.t_start, joint.t_end], atol=1e-12)
    np.testing.assert_allclose(sd_end, 0.0)


def test_a_limit_is_active_almost_always(star):
    _, _, plan = star
    t = plan.t_start + 5e-4 * np.arange(int((plan.t_end - plan.t_start) / 5e-4) + 1)
    theta, omega, alpha = plan.sample(t)
    tau = batch.inverse_dynamics(P, theta, omega, alpha)
    closeness = np.max(np.hstack([np.abs(q) / np.array(LIMITS.of(name)) for q, name in
                                  ((omega, "velocity"), (alpha, "acceleration"), (tau, "torque"))]), axis=1)
    assert np.mean(closeness >= 0.95) >= 0.95


def test_holds_at_rest_outside_and_starts_where_the_path_starts(star):
    _, joint, plan = star
    for t, sample in ((plan.t_start - 1.0, joint.samples[0]), (plan.t_end + 1.0, joint.samples[-1])):
        theta, omega, alpha, jerk = plan.evaluate(t)
        np.testing.assert_array_equal(theta, sample)
        assert not np.any(omega) and not np.any(alpha) and not np.any(jerk)
    np.testing.assert_allclose(plan.evaluate(plan.t_start + 1e-9)[0], joint.samples[0], atol=1e-9)
    np.testing.assert_allclose(plan.evaluate(plan.t_end - 1e-9)[0], joint.samples[-1], atol=1e-9)


def test_evaluate_equals_the_vectorised_sample(star):
    _, _, plan = star
    t = np.random.default_rng(22).uniform(plan.t_start, plan.t_end, 200)
    theta, omega, alpha = plan.sample(t)
    for k, x in enumerate(t):
        got = plan.evaluate(x)
        for a, b in zip(got[:3], (theta[k], omega[k], alpha[k])):
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)


def test_segments_map_to_the_new_clock_and_reference_plays_it(star):
    cart, joint, plan = star
    s, _, _ = plan.path_state(plan.segment_starts)
    np.testing.assert_allclose(s, cart.starts, atol=1e-9)
    ref = Reference(P, cart, plan, "combined", "inverse_dynamics")
    sample = ref(0.5 * (plan.t_start + plan.t_end))
    np.testing.assert_allclose(sample.theta, plan.evaluate(0.5 * (plan.t_start + plan.t_end))[0])
    peaks = measure_peaks(P, ref)
    for peak in peaks.acceleration:
        assert plan.segment_starts[peak.segment] <= peak.time <= plan.segment_starts[peak.segment + 1]


def test_torque_constraint_has_the_stock_toppra_coefficients(star):
    import toppra.constraint as tc

    _, joint, _ = star
    path, grid = PathGeometry(joint), np.linspace(joint.t_start, joint.t_end, 31)
    ours = torque_constraint(P, (1.2, 1.2, 1.2), interpolation=False).compute_constraint_params(path, grid)
    stock = tc.JointTorqueConstraint(lambda q, qd, qdd: inverse_dynamics(P, q, qd, qdd), [[-1.2, 1.2]] * 3,
                                     np.zeros(3)).compute_constraint_params(path, grid)
    for a, b in zip(ours[:5], stock[:5]):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_without_a_torque_limit_it_is_faster_and_the_velocity_limit_scales_time(star):
    _, joint, plan = star
    free = time_optimal_plan(P, joint, JointLimits(max_velocity=2.0, max_acceleration=20.0), grid_per_interval=20)
    assert free.t_end < plan.t_end
    # with velocity and acceleration limits scaled by 1/c and 1/c^2 the optimal timing is c times slower
    c = 2.0
    slow = time_optimal_plan(P, joint, JointLimits(max_velocity=2.0 / c, max_acceleration=20.0 / c ** 2),
                             grid_per_interval=20)
    assert slow.t_end - slow.t_start == pytest.approx(c * (free.t_end - free.t_start), rel=1e-3)


@pytest.mark.parametrize("limits,match", [
    (JointLimits(max_acceleration=20.0), "finite max_velocity for every joint; joint 1 has inf"),
    (JointLimits(max_velocity=2.0, max_acceleration=(20.0, math.inf, 20.0)), "max_acceleration .* joint 2"),
])
def test_unbounded_limits_are_refused(star, limits, match):
    _, joint, _ = star
    with pytest.raises(ParameterError, match=match):
        time_optimal_plan(P, joint, limits)


def test_cartesian_mode_and_other_paths_are_refused(star):
    cart, _, _ = star
    with pytest.raises(ParameterError, match="needs mode='combined'"):
        check_timing("time_optimal", "cartesian")
    with pytest.raises(ParameterError, match="timing='fast' must be one of"):
        check_timing("fast", "combined")
    check_timing("fixed", "cartesian")
    with pytest.raises(ParameterError, match="re-times a JointPlan"):
        time_optimal_plan(P, cart, LIMITS)


def test_torque_below_the_holding_torque_has_no_timing(star):
    _, joint, _ = star
    with pytest.raises(ParameterError, match="time-optimal timing failed"):
        time_optimal_plan(P, joint, JointLimits(max_velocity=2.0, max_acceleration=20.0, max_torque=0.3),
                          grid_per_interval=5)


def test_components_do_not_import_toppra_at_import_time():
    code = ("import sys, components.limits, components.time_optimal, components.path_tolerance, "
            "components.closed_loop, components.batch; print('toppra' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
