"""The passive-link lumping option and the MJCF text of the multibody model (no MuJoCo here)."""
import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest

from components.closed_loop import Reference
from components.cartesian import CartesianPlan, star_waypoints
from components.dynamics import holding_torque, kinetic_energy, potential_energy, total_energy
from components.joint_spline import JointPlan
from components.kinematics import inverse_kinematics, jacobian
from components.mjcf import MultibodyOptions, delta_mjcf
from components.parameters import ParameterError, RobotParameters
from components.plant import ScalarModel

P = RobotParameters()
PU = RobotParameters(passive_link_split="uniform_rod")
POSES = [(0.0, 0.0, -0.45), (0.1, 0.0, -0.42), (-0.05, 0.1, -0.55), (0.08, -0.08, -0.6), (0.0, 0.12, -0.38)]


def test_default_split_keeps_the_paper_values_bit_for_bit():
    # the printed formulas of paper-notes.md, evaluated as the code did before the option existed
    assert P.passive_link_split == "paper"
    assert P.I_eq == P.I_m + (P.m_b / 3.0 + 2.0 * P.m_l / 3.0 + P.m_c) * P.la ** 2
    assert P.m_eq == P.m_p + P.m_l + P.payload
    assert P.arm_mass_moment == (P.m_b / 2.0 + 2.0 * P.m_l / 3.0 + P.m_c) * P.la


def test_uniform_rod_split_puts_half_of_each_rod_at_each_end():
    assert PU.I_eq == pytest.approx(P.I_m + (P.m_b / 3 + P.m_l / 2) * P.la ** 2, rel=1e-15)
    assert PU.m_eq == pytest.approx(P.m_p + 1.5 * P.m_l, rel=1e-15)
    assert PU.arm_mass_moment == pytest.approx((P.m_b / 2 + P.m_l / 2) * P.la, rel=1e-15)
    # the mass is conserved by either split: 3 elbows + platform = 3 m_l + m_p
    for params in (P, PU):
        assert 3 * params.elbow_passive_mass + params.m_eq == pytest.approx(P.m_p + 3 * P.m_l, rel=1e-15)


def test_holding_torque_difference_between_the_splits_is_the_closed_form():
    # G = -k g cos(theta) + m_eq g Jx^T e_z, so paper - uniform = -(m_l la/6) g cos(theta) - (m_l/2) g Jx^T e_z
    for p in POSES:
        theta = inverse_kinematics(P, p)
        want = (-(P.m_l * P.la / 6.0) * P.g * np.cos(theta)
                - 0.5 * P.m_l * P.g * jacobian(P, theta).T @ np.array([0.0, 0.0, 1.0]))
        np.testing.assert_allclose(holding_torque(P, theta) - holding_torque(PU, theta), want, atol=1e-14)


def test_uniform_rod_split_runs_through_dynamics_and_the_scalar_plant():
    theta = inverse_kinematics(PU, [0.03, -0.02, -0.47])
    tau = holding_torque(PU, theta)
    out, _ = ScalarModel(PU).rk4_step(theta, [0, 0, 0], tau, 0.05, substeps=100)
    np.testing.assert_allclose(out, theta, atol=1e-12)                    # the plant holds still for 50 ms
    moved, _ = ScalarModel(P).rk4_step(theta, [0, 0, 0], tau, 0.05, substeps=100)
    assert np.max(np.abs(np.array(moved) - theta)) > 1e-4                 # the paper's plant does not
    # energy bookkeeping follows the split: V is the lumped masses' weight, T the lumped masses' motion
    w = np.array([0.3, -0.2, 0.1])
    v = jacobian(PU, theta) @ w
    assert kinetic_energy(PU, theta, w) == pytest.approx(0.5 * PU.I_eq * w @ w + 0.5 * PU.m_eq * v @ v, rel=1e-13)
    h = 1e-6
    grad = [(total_energy(PU, theta + h * e, np.zeros(3)) - total_energy(PU, theta - h * e, np.zeros(3))) / (2 * h)
            for e in np.eye(3)]
    np.testing.assert_allclose(tau, grad, atol=1e-8)
    assert potential_energy(PU, theta) != potential_energy(P, theta)


def test_reference_hold_feedforward_follows_the_split():
    plan = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
    theta0 = inverse_kinematics(P, star_waypoints()[0])
    for params in (P, PU):
        ref = Reference(params, plan, JointPlan.from_cartesian(params, plan, 10), "combined", "hold")
        np.testing.assert_array_equal(ref(0.0).tau_ff, holding_torque(params, theta0))
    assert np.max(np.abs(holding_torque(P, theta0) - holding_torque(PU, theta0))) > 1e-3


@pytest.mark.parametrize("value", ["half", "", 0.5, None])
def test_unknown_split_is_refused_naming_the_field(value):
    with pytest.raises(ParameterError, match="passive_link_split"):
        RobotParameters(passive_link_split=value)


def test_from_mapping_passes_the_split_through():
    assert RobotParameters.from_mapping({"passive_link_split": "uniform_rod", "la": "0.18"}) == PU
    assert replace(PU, passive_link_split="paper") == P


def _mjcf_tree(params=P, options=MultibodyOptions()):
    return ET.fromstring(delta_mjcf(params, options))


def test_mjcf_masses_and_rotor_inertia_are_the_table_1_values():
    params = RobotParameters(m_c=0.01, payload=0.05)
    root = _mjcf_tree(params)
    masses = {b.get("name"): float(b.find("inertial").get("mass")) for b in root.iter("body")}
    total = params.m_p + params.payload + 3 * (params.m_b + params.m_c + params.m_l)
    assert sum(masses.values()) == pytest.approx(total, rel=1e-15)
    assert masses["platform"] == pytest.approx(params.m_p + params.payload, rel=1e-15)
    for i in (1, 2, 3):
        assert masses[f"upper_arm_{i}"] == pytest.approx(params.m_b + params.m_c, rel=1e-15)
        assert masses[f"rod_{i}a"] + masses[f"rod_{i}b"] == pytest.approx(params.m_l, rel=1e-15)
    hinges = [j for j in root.iter("joint") if j.get("name", "").startswith("shoulder_")]
    assert [float(j.get("armature")) for j in hinges] == [params.I_m] * 3
    # the upper arm about its shoulder: m_b la^2/3 + m_c la^2 (uniform rod plus the joint mass)
    arm = next(b for b in root.iter("body") if b.get("name") == "upper_arm_1").find("inertial")
    x = float(arm.get("pos").split()[0])
    i_yy = float(arm.get("diaginertia").split()[1])
    m_arm = params.m_b + params.m_c
    assert i_yy + m_arm * x ** 2 == pytest.approx(params.m_b * params.la ** 2 / 3 + params.m_c * params.la ** 2,
                                                 rel=1e-14)
    assert m_arm * x == pytest.approx(params.m_b * params.la / 2 + params.m_c * params.la, rel=1e-15)


def test_mjcf_has_six_closures_three_motors_and_no_friction():
    root = _mjcf_tree()
    connects = list(root.find("equality"))
    assert len(connects) == 6 and all(c.tag == "connect" for c in connects)
    motors = list(root.find("actuator"))
    assert [(m.get("joint"), m.get("gear"), m.get("ctrllimited")) for m in motors] == [
        (f"shoulder_{i}", "1", "false") for i in (1, 2, 3)]
    for joint in root.iter("joint"):
        assert joint.get("damping") in (None, "0") and joint.get("frictionloss") in (None, "0")
    option = root.find("option")
    assert option.get("gravity") == f"0 0 {-P.g!r}" and option.get("timestep") == "0.0001"


@pytest.mark.parametrize("kwargs,match", [({"timestep": 0.0}, "timestep"), ({"integrator": "RK2"}, "integrator"),
                                          ({"solref": (1e-4, 1.0)}, "solref"), ({"solimp": (0.9, 0.95)}, "solimp"),
                                          ({"solimp": (1.0, 1.0, 0.001, 0.5, 2.0)}, "solimp")])
def test_bad_multibody_options_name_the_field(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        MultibodyOptions(**kwargs)
