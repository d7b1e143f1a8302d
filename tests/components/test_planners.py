"""Cartesian LSPB planner and quintic joint-space spline."""
import math

import numpy as np
import pytest

from components.cartesian import CartesianPlan, lspb, lspb_blend_fraction, parse_waypoints, star_waypoints
from components.joint_spline import JointPlan, path_deviation
from components.kinematics import WorkspaceError, forward_kinematics
from components.parameters import ParameterError, RobotParameters

P = RobotParameters()


@pytest.mark.parametrize("s_p", [0.05, 0.2, 0.5])
def test_lspb_ends_and_continuity(s_p):
    assert lspb(0.0, s_p)[0] == 0.0
    assert lspb(1.0, s_p)[0] == 1.0
    for s in (s_p, 1 - s_p):  # position and velocity continuous across both blends
        for k in (0, 1):
            assert lspb(s - 1e-12, s_p)[k] == pytest.approx(lspb(s + 1e-12, s_p)[k], abs=1e-9)
    assert lspb(0.0, s_p)[1] == 0.0 and lspb(1.0, s_p)[1] == 0.0
    s = np.linspace(0, 1, 10001)  # d lambda / ds integrates to lambda
    lam, dlam, _ = lspb(s, s_p)
    np.testing.assert_allclose(np.cumsum(dlam[:-1] + dlam[1:]) / 2 * 1e-4, lam[1:], atol=1e-7)


def test_segment_duration_is_eq_26_and_profile_reaches_v_and_a():
    v, a, L = 0.08, 1.0, 0.07
    T, s_p = lspb_blend_fraction(L, v, a)
    assert T == pytest.approx(2 * v / a + (L - v ** 2 / a) / v)
    plan = CartesianPlan.plan([[0, 0, -0.45], [L, 0, -0.45]], v, a)
    assert plan.t_end == pytest.approx(T)
    _, vel, acc = plan.evaluate(T / 2)
    assert np.linalg.norm(vel) == pytest.approx(v, rel=1e-12)
    _, _, acc = plan.evaluate(0.5 * v / a)
    assert np.linalg.norm(acc) == pytest.approx(a, rel=1e-12)


def test_triangular_profile_on_short_segment():
    v, a, L = 0.08, 1.0, 0.004   # L < v^2 / a: no cruise
    T, s_p = lspb_blend_fraction(L, v, a)
    assert s_p == pytest.approx(0.5)
    assert T == pytest.approx(2 * np.sqrt(L / a))
    plan = CartesianPlan.plan([[0, 0, -0.45], [L, 0, -0.45]], v, a)
    _, vel, _ = plan.evaluate(T / 2)
    assert np.linalg.norm(vel) == pytest.approx(np.sqrt(a * L)) and np.linalg.norm(vel) < v


def test_plan_passes_waypoints_at_rest_and_holds_outside():
    plan = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
    assert plan.t_end == pytest.approx(9.88, abs=0.005)   # paper-notes.md
    for i, t in enumerate(plan.starts):
        p, v, _ = plan.evaluate(t)
        np.testing.assert_allclose(p, plan.waypoints[i], atol=1e-15)
        np.testing.assert_allclose(v, 0.0, atol=1e-15)
    np.testing.assert_array_equal(plan.evaluate(-1.0)[0], plan.waypoints[0])
    np.testing.assert_array_equal(plan.evaluate(99.0)[0], plan.waypoints[-1])
    t = np.linspace(0, plan.t_end, 40001)  # velocity is the derivative of position (a jumps: O(a dt))
    pos = plan.positions(t)
    vel = np.array([plan.evaluate(x)[1] for x in t])
    np.testing.assert_allclose(np.gradient(pos, t, axis=0)[1:-1], vel[1:-1], atol=2e-4)


def test_interpolation_points():
    plan = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
    t, pts, seg = plan.interpolation_points(10)
    assert len(t) == 101 and pts.shape == (101, 3)
    np.testing.assert_array_equal(pts[::10], plan.waypoints)
    np.testing.assert_allclose(t[::10], plan.starts)
    for k in (3, 57):
        np.testing.assert_allclose(plan.evaluate(t[k])[0], pts[k], atol=1e-15)


@pytest.mark.parametrize("waypoints,speed,accel,match", [
    ([[0, 0, -0.45]], 0.08, 1.0, "at least 2"),
    ([[0, 0, -0.45], [0, 0, -0.45]], 0.08, 1.0, "coincide"),
    ([[0, 0, -0.45], [0.1, 0, -0.45]], 0.0, 1.0, "speed"),
    ([[0, 0, -0.45], [0.1, 0, -0.45]], 0.08, -1.0, "acceleration"),
    ([[0, 0, -0.45], [np.nan, 0, -0.45]], 0.08, 1.0, "waypoint 1"),
    ([[0, 0, -0.45], [0.1, 0, -0.45]], float("nan"), 1.0, "speed"),
])
def test_bad_plan_input(waypoints, speed, accel, match):
    with pytest.raises(ParameterError, match=match):
        CartesianPlan.plan(waypoints, speed, accel)


def test_parse_waypoints():
    np.testing.assert_array_equal(parse_waypoints(""), star_waypoints())
    np.testing.assert_array_equal(parse_waypoints("0,0,-0.4; 0.1,0,-0.45;"), [[0, 0, -0.4], [0.1, 0, -0.45]])
    with pytest.raises(ParameterError, match="waypoint 1 '0.1,zero,-0.45'"):
        parse_waypoints("0,0,-0.4;0.1,zero,-0.45")
    with pytest.raises(ParameterError, match="waypoint 0"):
        parse_waypoints("0,0")


_M = np.array([[1, 26, 66, 26, 1, 0], [-5, -50, 0, 50, 5, 0], [10, 20, -60, 20, 10, 0],
               [-10, 20, 0, -20, 10, 0], [5, -20, 30, -20, 5, 0], [-1, 5, -10, 10, -5, 1]]) / 120.0
"""The basis matrix of eq. 30: theta(u) = [1 u ... u^5] M [P_j .. P_j+5]."""


def _basis_row(order, u):
    """d^order/du^order of [1 u u^2 u^3 u^4 u^5] @ M at u."""
    powers = [math.perm(k, order) * u ** (k - order) if k >= order else 0.0 for k in range(6)]
    return np.array(powers) @ _M


def _paper_bspline(theta, ends):
    """Independent construction: the paper's uniform quintic B-spline (eqs. 30-33), dense solve.

    Control points P_0..P_{m+4}; segment j in [0, m) uses P_j..P_{j+5}. Rows: 2 end
    conditions at u = 0 of segment 0, the m + 1 interpolation conditions (eq. 31), 2 end
    conditions at u = 1 of segment m - 1. Returns (j, u, order) -> derivative per unit u.
    """
    m = len(theta) - 1
    n = m + 5
    A, b = np.zeros((n, n)), np.zeros(n)
    first, second = {"rest": (1, 2), "paper": (2, 3)}[ends]
    A[0, 0:6], A[1, 0:6] = _basis_row(first, 0.0), _basis_row(second, 0.0)
    for j in range(m):
        A[2 + j, j:j + 6] = _basis_row(0, 0.0)
        b[2 + j] = theta[j]
    A[m + 2, m - 1:m + 5] = _basis_row(0, 1.0)        # the last sample, at the end of segment m - 1
    b[m + 2] = theta[m]
    A[m + 3, m - 1:m + 5], A[m + 4, m - 1:m + 5] = _basis_row(first, 1.0), _basis_row(second, 1.0)
    ctrl = np.linalg.solve(A, b)
    return lambda j, u, order=0: _basis_row(order, u) @ ctrl[j:j + 6]


@pytest.mark.parametrize("ends", ["rest", "paper"])
def test_spline_matches_paper_uniform_bspline(ends):
    rng = np.random.default_rng(7)
    m, dt = 24, 0.05
    theta = np.cumsum(rng.normal(0, 0.05, m + 1))
    plan = JointPlan.from_samples(dt * np.arange(m + 1), np.stack([theta] * 3, axis=1), ends)
    paper = _paper_bspline(theta, ends)
    for j in (0, 5, 23):
        for u in (0.0, 0.3, 0.77):
            t = dt * (j + u)
            for order in range(4):
                ours = plan.derivatives([t], order)[0, 0]
                assert ours == pytest.approx(paper(j, u, order) / dt ** order, abs=1e-9 / dt ** order)


@pytest.mark.parametrize("ends,orders", [("rest", (1, 2)), ("paper", (2, 3))])
def test_spline_interpolates_meets_ends_and_is_smooth(ends, orders):
    plan_c = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
    plan = JointPlan.from_cartesian(P, plan_c, 10, ends)
    np.testing.assert_allclose(plan.derivatives(plan.times), plan.samples, atol=1e-12)
    for t in (plan.t_start, plan.t_end):
        for order in orders:
            np.testing.assert_allclose(plan.derivatives([t], order), 0.0, atol=1e-9)
    eps = 1e-9
    knots = plan.times[1:-1]
    for order in range(5):  # derivatives 0..4 continuous at every knot
        left, right = plan.derivatives(knots - eps, order), plan.derivatives(knots + eps, order)
        scale = np.max(np.abs(plan.derivatives(knots, order))) + 1.0
        assert np.max(np.abs(left - right)) < 1e-4 * scale


def test_fast_evaluation_equals_spline():
    plan = JointPlan.from_cartesian(P, CartesianPlan.plan(star_waypoints(), 0.08, 1.0), 10)
    for t in np.random.default_rng(8).uniform(plan.t_start, plan.t_end, 50):
        values = plan.evaluate(t)
        for order in range(4):
            np.testing.assert_allclose(values[order], plan.derivatives([t], order)[0], rtol=1e-10, atol=1e-10)
    theta, omega, _, _ = plan.evaluate(plan.t_end + 1)
    np.testing.assert_array_equal(theta, plan.samples[-1])
    np.testing.assert_array_equal(omega, 0.0)


def test_path_deviation_shrinks_with_more_samples():
    plan_c = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
    dev10 = path_deviation(P, JointPlan.from_cartesian(P, plan_c, 10), plan_c.waypoints)
    dev20 = path_deviation(P, JointPlan.from_cartesian(P, plan_c, 20), plan_c.waypoints)
    assert 0.0 < dev20 < dev10 < 2e-3
    # the samples themselves are on the straight edges
    plan = JointPlan.from_cartesian(P, plan_c, 10)
    np.testing.assert_allclose(forward_kinematics(P, plan.samples), plan_c.interpolation_points(10)[1], atol=1e-12)


def test_unreachable_waypoint_reported_with_sample_index():
    plan_c = CartesianPlan.plan([[0, 0, -0.45], [0, 0, -0.75]], 0.08, 1.0)
    with pytest.raises(WorkspaceError, match="out of reach") as err:
        JointPlan.from_cartesian(P, plan_c, 10)
    assert err.value.index is not None and err.value.point[2] < -0.67


def test_lspb_scalar_path_equals_array_path():
    s = np.linspace(-0.1, 1.1, 241)
    for s_p in (0.07, 0.3, 0.5):
        arrays = lspb(s, s_p)
        for k, x in enumerate(s):
            assert lspb(float(x), s_p) == pytest.approx(tuple(a[k] for a in arrays), abs=1e-15)
