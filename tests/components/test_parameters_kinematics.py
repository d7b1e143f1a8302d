"""Kinematics invariants: IK/FK round trips, Jacobians against finite differences."""
import numpy as np
import pytest

from components.cartesian import star_waypoints
from components.kinematics import (WorkspaceError, SingularityError, check_conditioning, forward_kinematics,
                                   inverse_kinematics, jacobian, jacobian_inverse, jxdot_thetadot,
                                   joint_acceleration, cartesian_acceleration)
from components.parameters import ParameterError, RobotParameters

P = RobotParameters()


def workspace_sample(rng, n):
    """Points in a cylinder well inside the reachable space (m)."""
    r = 0.15 * np.sqrt(rng.uniform(0, 1, n))
    a = rng.uniform(0, 2 * np.pi, n)
    return np.stack([r * np.cos(a), r * np.sin(a), rng.uniform(-0.60, -0.35, n)], axis=1)


def test_published_reference_poses():
    # paper-notes.md: theta = 0 at z = -0.41758 m; 9.818 deg at z = -0.45 m
    np.testing.assert_allclose(inverse_kinematics(P, [0, 0, -0.41758]), 0.0, atol=1e-4)
    np.testing.assert_allclose(np.degrees(inverse_kinematics(P, [0, 0, -0.45])), 9.818, atol=1e-3)
    # the exact height of theta = 0: (R - r + la)^2 + z^2 = lb^2
    z0 = -np.sqrt(P.lb ** 2 - (P.R - P.r + P.la) ** 2)
    np.testing.assert_allclose(inverse_kinematics(P, [0, 0, z0]), 0.0, atol=1e-14)


def test_ik_then_fk_random_workspace():
    pts = workspace_sample(np.random.default_rng(1), 2000)
    back = forward_kinematics(P, inverse_kinematics(P, pts))
    assert np.max(np.abs(back - pts)) < 1e-12


def test_ik_exact_where_K_vanishes_on_axis():
    # K = 0 on the axis where lb^2 - la^2 - z^2 - (R-r)^2 + 2 (R-r) la = 0
    d = P.R - P.r
    z = -np.sqrt(P.lb ** 2 - P.la ** 2 - d ** 2 + 2 * d * P.la)
    assert z == pytest.approx(-0.4927, abs=1e-4)
    theta = inverse_kinematics(P, [0, 0, z])
    assert np.all(np.isfinite(theta))
    np.testing.assert_allclose(forward_kinematics(P, theta), [0, 0, z], atol=1e-12)


def test_ik_fk_near_the_axis_workspace_boundary():
    # along the axis the workspace is z in [-0.6733, -0.3056] (paper-notes.md)
    for z in (-0.30565, -0.6732):
        p = np.array([0.0, 0.0, z])
        np.testing.assert_allclose(forward_kinematics(P, inverse_kinematics(P, p)), p, atol=1e-12)


@pytest.mark.parametrize("point", [(0, 0, -0.70), (0, 0, -0.29), (0.6, 0, -0.45)])
def test_unreachable_point_is_named(point):
    with pytest.raises(WorkspaceError) as err:
        inverse_kinematics(P, point)
    assert f"{point[2]:.6g}" in str(err.value)
    np.testing.assert_allclose(err.value.point, point)


def test_unreachable_sample_index_reported():
    pts = np.array([[0, 0, -0.45], [0, 0, -0.5], [0, 0, -0.8]])
    with pytest.raises(WorkspaceError) as err:
        inverse_kinematics(P, pts)
    assert err.value.index == 2


def test_jacobian_against_finite_differences_of_fk():
    rng = np.random.default_rng(2)
    for p in workspace_sample(rng, 20):
        theta = inverse_kinematics(P, p)
        h = 1e-6
        fd = np.stack([(forward_kinematics(P, theta + h * e) - forward_kinematics(P, theta - h * e)) / (2 * h)
                       for e in np.eye(3)], axis=1)
        np.testing.assert_allclose(jacobian(P, theta), fd, atol=1e-8)
        np.testing.assert_allclose(jacobian(P, theta) @ jacobian_inverse(P, theta), np.eye(3), atol=1e-12)


def test_jxdot_thetadot_against_finite_differences():
    rng = np.random.default_rng(3)
    for p in workspace_sample(rng, 10):
        theta, w = inverse_kinematics(P, p), rng.normal(0, 1, 3)
        h = 1e-6
        d_jx = (jacobian(P, theta + h * w) - jacobian(P, theta - h * w)) / (2 * h)
        np.testing.assert_allclose(jxdot_thetadot(P, theta, w), d_jx @ w, atol=1e-7)
        a = rng.normal(0, 1, 3)
        xdd = cartesian_acceleration(P, theta, w, a)
        np.testing.assert_allclose(joint_acceleration(P, theta, w, xdd), a, atol=1e-10)


def test_conditioning_refuses_near_singular_pose():
    theta = inverse_kinematics(P, [0, 0, -0.45])
    check_conditioning(P, theta)  # a good pose passes
    lo, hi = 0.0, 0.6   # find the edge of the workspace along +x at z = -0.45 m by bisection
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        try:
            inverse_kinematics(P, [mid, 0, -0.45])
            lo = mid
        except WorkspaceError:
            hi = mid
    theta_edge = inverse_kinematics(P, [lo - 1e-9, 0, -0.45])  # a chain 1 nm from full stretch
    with pytest.raises(SingularityError, match="cond"):
        check_conditioning(P, theta_edge, limit=1e3)


@pytest.mark.parametrize("field,value", [("la", 0.0), ("lb", -1.0), ("m_p", 0.0), ("I_m", -1e-5),
                                         ("payload", -0.1), ("g", float("nan"))])
def test_invalid_parameters_name_the_field(field, value):
    with pytest.raises(ParameterError, match=field):
        RobotParameters(**{field: value})


def test_geometry_that_cannot_be_assembled():
    with pytest.raises(ParameterError, match="assembled"):
        RobotParameters(R=1.0, r=0.01, la=0.1, lb=0.2)


def test_star_is_reachable_and_closed():
    star = star_waypoints()
    assert star.shape == (11, 3)
    np.testing.assert_array_equal(star[0], star[-1])
    np.testing.assert_allclose(star[0], [0, 0.1, -0.45], atol=1e-15)
    inverse_kinematics(P, star)
