"""The in-process closed loop: the paper's experiment without FMI."""
import numpy as np
import pytest

from components.cartesian import CartesianPlan, star_waypoints
from components.closed_loop import Reference, simulate
from components.dynamics import holding_torque, inverse_dynamics
from components.joint_spline import JointPlan
from components.kinematics import forward_kinematics, inverse_kinematics
from components.parameters import ParameterError, RobotParameters
from components.pid import PIDGains

P = RobotParameters()
PLAN = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
JOINT = JointPlan.from_cartesian(P, PLAN, 10)


def test_cartesian_reference_is_ik_of_plan_and_rates_match_differences():
    ref = Reference(P, PLAN, JOINT, "cartesian")
    t, h = 2.345, 1e-6
    r = ref(t)
    np.testing.assert_allclose(forward_kinematics(P, r.theta), PLAN.evaluate(t)[0], atol=1e-12)
    np.testing.assert_allclose(r.omega, (ref(t + h).theta - ref(t - h).theta) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(r.alpha, (ref(t + h).omega - ref(t - h).omega) / (2 * h), atol=1e-5)


def test_feedforward_options():
    theta0 = inverse_kinematics(P, PLAN.waypoints[0])
    np.testing.assert_allclose(Reference(P, PLAN, JOINT, "combined", "hold")(3.0).tau_ff, holding_torque(P, theta0))
    r = Reference(P, PLAN, JOINT, "combined", "inverse_dynamics")(3.0)
    np.testing.assert_allclose(r.tau_ff, inverse_dynamics(P, r.theta, r.omega, r.alpha))
    with pytest.raises(ParameterError, match="bogus"):
        Reference(P, PLAN, JOINT, "combined", "bogus")
    with pytest.raises(ParameterError, match="mode"):
        Reference(P, PLAN, JOINT, "joint")


def test_inverse_dynamics_feedforward_tracks_exactly_without_feedback():
    # with perfect feedforward and zero gains the plant follows the spline (up to RK4 and hold error)
    ref = Reference(P, PLAN, JOINT, "combined", "inverse_dynamics")
    out = simulate(P, ref, PIDGains(Kp=(0.0,) * 3, Ki=(0.0,) * 3, Kd=(0.0,) * 3, sample_time=1e-4), 0.5)
    assert np.max(np.abs(out["theta_ref"] - out["theta"])) < 1e-4
    assert np.ptp(out["theta_ref"][:, 0]) > 1e-3


def test_star_with_pid_stays_within_paper_error_and_combined_smooths_torque():
    res = {m: simulate(P, Reference(P, PLAN, JOINT, m), PIDGains(), 10.0) for m in ("cartesian", "combined")}
    for out in res.values():
        assert len(out["time"]) == 20001
        assert np.max(np.abs(out["theta_ref"] - out["theta"])) < 5e-3
    rate = {m: np.max(np.abs(np.diff(o["tau"], axis=0)), axis=0) for m, o in res.items()}
    assert np.all(rate["combined"] < 0.5 * rate["cartesian"])
