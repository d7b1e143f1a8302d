"""PID against hand-computed steps; loop analysis against a hand-derived case."""
import math

import numpy as np
import pytest

from components.analysis import analyse_pid, joint_loop, linearise
from components.cartesian import star_waypoints
from components.dynamics import holding_torque
from components.kinematics import inverse_kinematics
from components.parameters import ParameterError, RobotParameters
from components.pid import PIDGains, PIDState, pid_step


def test_pid_hand_computed_sequence():
    g = PIDGains(Kp=(2.0, 1.0, 0.0), Ki=(10.0, 0.0, 1.0), Kd=(0.5, 0.0, 0.0), sample_time=0.1)
    errors = [(1.0, 1.0, 1.0), (0.5, -1.0, 2.0), (-0.5, 0.0, 0.0)]
    ff = [(0.0, 0.0, 0.0), (1.0, 0.0, -1.0), (0.0, 0.0, 0.0)]
    # joint 1 by hand: I = 0.1, 0.15, 0.10; D = 0, -5, -10
    #  tau = 2*1 + 10*0.1 + 0 = 3.0; 2*0.5 + 10*0.15 + 0.5*(-5) + 1 = 1.0; 2*(-0.5) + 10*0.1 + 0.5*(-10) = -5.0
    expected = [(3.0, 1.0, 0.1), (1.0, -1.0, 0.3 - 1.0), (-5.0, 0.0, 0.3)]
    state = PIDState()
    for e, f, want in zip(errors, ff, expected):
        tau, state = pid_step(g, state, e, f)
        np.testing.assert_allclose(tau, want, atol=1e-12)


def test_pid_derivative_filter_and_limit_with_anti_windup():
    g = PIDGains(Kp=(0.0,) * 3, Ki=(0.0,) * 3, Kd=(1.0,) * 3, sample_time=0.1, derivative_filter=0.1)
    _, s = pid_step(g, PIDState(), (0.0,) * 3)
    tau, s = pid_step(g, s, (1.0,) * 3)           # D = (0.1*0 + 1)/(0.2) = 5
    np.testing.assert_allclose(tau, 5.0)
    tau, s = pid_step(g, s, (1.0,) * 3)           # D = (0.1*5 + 0)/0.2 = 2.5
    np.testing.assert_allclose(tau, 2.5)
    lim = PIDGains(Kp=(10.0,) * 3, Ki=(1.0,) * 3, Kd=(0.0,) * 3, sample_time=0.1, torque_limit=2.0)
    s = PIDState()
    for _ in range(50):
        tau, s = pid_step(lim, s, (1.0, -1.0, 0.1))
    np.testing.assert_allclose(tau[:2], (2.0, -2.0))
    assert s.integral[0] == 0.0 and s.integral[1] == 0.0   # frozen while saturated
    assert s.integral[2] == pytest.approx(50 * 0.1 * 0.1)   # unsaturated joint integrates


@pytest.mark.parametrize("kw,match", [({"Kp": (1.0, 2.0)}, "Kp"), ({"Kd": (1.0, -2.0, 1.0)}, r"Kd\[2\]"),
                                      ({"sample_time": 0.0}, "sample_time"), ({"torque_limit": 0.0}, "torque_limit")])
def test_bad_gains(kw, match):
    with pytest.raises(ParameterError, match=match):
        PIDGains(**kw)


def test_margins_hand_derived_pd_on_double_integrator():
    # L(s) = (Kd s + Kp)/(J s^2): crossover w^2 = (Kd^2 + sqrt(Kd^4 + 4 J^2 Kp^2)) / (2 J^2),
    # phase margin atan(Kd w / Kp)
    J, kp, kd = 0.02, 75.0, 10.0
    w = math.sqrt((kd ** 2 + math.sqrt(kd ** 4 + 4 * J ** 2 * kp ** 2)) / (2 * J ** 2))
    loop = joint_loop(J, 0.0, kp, 0.0, kd, 5e-4)
    assert loop.gain_margin == math.inf     # the phase of L stays above -180 deg
    assert loop.crossover_rad_s == pytest.approx(w, rel=1e-6)
    assert loop.phase_margin_deg == pytest.approx(math.degrees(math.atan(kd * w / kp)), rel=1e-6)
    # closed-loop poles: J s^2 + kd s + kp = 0
    np.testing.assert_allclose(np.sort_complex(loop.poles), np.sort_complex(np.roots([J, kd, kp])), rtol=1e-8)


def test_continuous_gain_margin_of_a_third_order_loop():
    # L = K / (s (s + 1)^2): phase -180 deg at w = 1, |L(j1)| = K / 2, so GM = 2 / K
    import control as ct

    from components.analysis import continuous_gain_margin

    K = 0.5
    loop = ct.tf([K], [1, 2, 1, 0])
    assert continuous_gain_margin(loop, 1.0, 0.0) == pytest.approx(2.0 / K, rel=1e-6)


def test_linearisation_is_the_holding_torque_slope_and_paper_margins_positive():
    P = RobotParameters()
    theta0 = inverse_kinematics(P, star_waypoints()[0])
    inertia, stiffness = linearise(P, theta0)
    h = 1e-4
    e0 = np.array([h, 0, 0])
    assert stiffness[0] == pytest.approx((holding_torque(P, theta0 + e0)[0] - holding_torque(P, theta0)[0]) / h,
                                         rel=1e-3)
    for loop in analyse_pid(P, PIDGains(), theta0):
        assert loop.gain_margin == math.inf     # continuous: only the resonance jump, no crossover
        assert np.all(loop.poles.real < 0)
        assert np.all(np.abs(loop.sampled_poles) < 1)
        assert 1.0 < loop.sampled_gain_margin < math.inf
        assert 0.0 < loop.sampled_phase_margin_deg < loop.phase_margin_deg < 180.0


def test_multirate_pid_is_the_discrete_pid_with_errors_held_over_the_plant_step():
    """C_eff(z) at h_p = 2 h_c against components.pid run at h_c on an error that changes every 2 samples:
    the torque the plant takes (at its step starts) is C_eff's response, sample for sample."""
    import control as ct

    from components.analysis import pid_transfer_functions
    from components.pid import PIDGains, PIDState, pid_step

    h_c, r = 5e-4, 2
    gains = PIDGains(sample_time=h_c)
    rng = np.random.default_rng(4)
    e = rng.normal(0, 1e-3, 60)                       # one error per plant step, held r samples
    state, applied = PIDState(), []
    for ej in e:
        for i in range(r):
            tau, state = pid_step(gains, state, (ej, 0.0, 0.0))
            if i == 0:
                applied.append(tau[0])
    _, c_eff = pid_transfer_functions(gains.Kp[0], gains.Ki[0], gains.Kd[0], h_c, r * h_c)
    assert c_eff.dt == pytest.approx(r * h_c)
    response = ct.forced_response(c_eff, T=np.arange(len(e)) * r * h_c, U=e).outputs
    # from the second sample on: the discrete PID starts with D_0 = 0, a transfer function with e_(-1) = 0
    np.testing.assert_allclose(response[1:], applied[1:], rtol=1e-9, atol=1e-12)


def test_coupled_loop_is_unstable_exactly_when_the_pid_runs_faster_than_its_plant():
    """The coupled 3x3 loop: stable at 0.5 ms and at 1 ms, unstable with the PID at 0.5 ms on a plant held
    for 1 ms (the co-simulation diverges within 0.75 s: tests/orchestrator/test_multirate.py)."""
    import warnings

    from components.analysis import analyse_pid, coupled_pole_radius
    from components.pid import PIDGains
    from components.planner import PlannerSettings

    settings = PlannerSettings()
    theta0 = settings.plan()(0.0).theta
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert coupled_pole_radius(settings.robot, PIDGains(), theta0) < 1.0
        assert coupled_pole_radius(settings.robot, PIDGains(sample_time=1e-3), theta0) < 1.0
        assert coupled_pole_radius(settings.robot, PIDGains(), theta0, plant_step=1e-3) > 1.01
        # each joint alone still has gain margin: it is the coupling through M that tips it over
        assert all(lp.sampled_gain_margin > 1.0 for lp in analyse_pid(settings.robot, PIDGains(), theta0, 1e-3))
