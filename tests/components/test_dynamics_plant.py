"""Dynamics invariants: inverse/forward identity, energy conservation, holding torque, RK4 accuracy."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from components.dynamics import (forward_dynamics, holding_torque, inverse_dynamics, kinetic_energy,
                                 mass_matrix, total_energy)
from components.kinematics import inverse_kinematics, jacobian
from components.parameters import RobotParameters
from components.plant import ScalarModel, state_derivative

P = RobotParameters()
THETA0 = inverse_kinematics(P, [0.03, -0.02, -0.47])


def test_mass_matrix_symmetric_positive_and_kinetic_energy_is_lumped_masses():
    rng = np.random.default_rng(4)
    M = mass_matrix(P, THETA0)
    np.testing.assert_allclose(M, M.T, atol=1e-15)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    w = rng.normal(0, 1, 3)
    v = jacobian(P, THETA0) @ w
    expected = 0.5 * P.I_eq * w @ w + 0.5 * P.m_eq * v @ v   # independent: sum of lumped parts
    assert kinetic_energy(P, THETA0, w) == pytest.approx(expected, rel=1e-13)


def test_inverse_then_forward_dynamics_is_identity():
    rng = np.random.default_rng(5)
    for _ in range(10):
        w, a = rng.normal(0, 2, 3), rng.normal(0, 20, 3)
        tau = inverse_dynamics(P, THETA0, w, a)
        np.testing.assert_allclose(forward_dynamics(P, THETA0, w, tau), a, atol=1e-10)


def test_holding_torque_keeps_robot_still():
    tau = holding_torque(P, THETA0)
    np.testing.assert_allclose(forward_dynamics(P, THETA0, np.zeros(3), tau), 0.0, atol=1e-12)
    theta, omega = ScalarModel(P).rk4_step(THETA0, [0, 0, 0], tau, 5e-4, substeps=1000)
    np.testing.assert_allclose(theta, THETA0, atol=1e-12)


def test_holding_torque_equals_gradient_of_potential_energy():
    h = 1e-6
    grad = [(total_energy(P, THETA0 + h * e, np.zeros(3)) - total_energy(P, THETA0 - h * e, np.zeros(3))) / (2 * h)
            for e in np.eye(3)]
    np.testing.assert_allclose(holding_torque(P, THETA0), grad, atol=1e-8)


def _free_motion_energy(params, duration, omega0):
    theta0 = inverse_kinematics(params, [0.03, -0.02, -0.47])
    sol = solve_ivp(lambda t, y: state_derivative(params, y, np.zeros(3)), (0, duration),
                    np.concatenate([theta0, omega0]), method="DOP853", rtol=1e-13, atol=1e-13, dense_output=True)
    assert sol.success
    energies = np.array([total_energy(params, y[:3], y[3:]) for y in sol.sol(np.linspace(0, duration, 51)).T])
    return energies, np.max(np.abs(sol.y[:3, -1] - theta0))


def test_energy_conserved_over_one_second_of_free_motion():
    # without gravity the robot coasts for 1 s: T is conserved although M(theta) changes
    energies, moved = _free_motion_energy(RobotParameters(g=0.0), 1.0, [0.3, -0.2, 0.1])
    assert np.max(np.abs(energies - energies[0])) / abs(energies[0]) < 1e-9
    assert moved > 0.1


def test_energy_conserved_while_falling_under_gravity():
    # with gravity and zero torque the arms fall through a large swing within 0.25 s
    energies, moved = _free_motion_energy(P, 0.25, [0.5, -0.3, 0.2])
    assert np.max(np.abs(energies - energies[0])) / abs(energies[0]) < 1e-9
    assert moved > 0.5


def test_scalar_model_matches_numpy_reference():
    rng = np.random.default_rng(6)
    model = ScalarModel(P)
    for _ in range(20):
        theta = inverse_kinematics(P, [rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.6, -0.38)])
        w, tau = rng.normal(0, 2, 3), rng.normal(0, 1, 3)
        np.testing.assert_allclose(model.acceleration(theta, w, tau), forward_dynamics(P, theta, w, tau),
                                   rtol=1e-11, atol=1e-11)


def test_rk4_agrees_with_tight_adaptive_solution():
    tau = holding_torque(P, THETA0) + np.array([0.05, -0.03, 0.02])
    model = ScalarModel(P)
    theta, omega = list(THETA0), [0.0, 0.0, 0.0]
    for _ in range(1000):  # 0.5 s at 0.5 ms
        theta, omega = model.rk4_step(theta, omega, tau, 5e-4)
    sol = solve_ivp(lambda t, y: state_derivative(P, y, tau), (0, 0.5), np.concatenate([THETA0, np.zeros(3)]),
                    method="DOP853", rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(theta, sol.y[:3, -1], atol=1e-7)
    assert np.max(np.abs(np.array(theta) - THETA0)) > 1e-2  # it really moved


def test_scalar_joint_motion_matches_numpy_kinematics():
    from components.kinematics import WorkspaceError, joint_acceleration, joint_velocity

    rng = np.random.default_rng(11)
    model = ScalarModel(P)
    for _ in range(20):
        p = np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.6, -0.38)])
        v, a = rng.normal(0, 0.1, 3), rng.normal(0, 1.0, 3)
        th, w, acc = model.joint_motion(p, v, a)
        theta = inverse_kinematics(P, p)
        np.testing.assert_allclose(th, theta, atol=1e-13)
        np.testing.assert_allclose(w, joint_velocity(P, theta, v, p), atol=1e-12)
        np.testing.assert_allclose(acc, joint_acceleration(P, theta, w, a, p), atol=1e-10)
    with pytest.raises(WorkspaceError, match="-0.9"):
        model.inverse_kinematics((0.0, 0.0, -0.9))
