"""The MuJoCo multibody plant: statics, energy, closed chains, closed loop, and its FMU through fmpy."""
import math

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from components.cartesian import CartesianPlan, star_waypoints
from components.closed_loop import Reference, simulate
from components.dynamics import holding_torque, inverse_dynamics, kinetic_energy, potential_energy
from components.joint_spline import JointPlan
from components.kinematics import constraint_matrices, forward_kinematics, inverse_kinematics, jacobian
from components.mjcf import MultibodyOptions
from components.parameters import RobotParameters
from components.pid import PIDGains, PIDState, pid_step
from fmus.sources.delta_multibody_model import DeltaMultibodyModel
from orchestrator.fmi.base import FmuError
from orchestrator.fmi.fmi2_cs import Fmi2CoSimulation as Fmu

P = RobotParameters()
PU = RobotParameters(passive_link_split="uniform_rod")
#: five poses across the workspace (m): centre, near the top, low, far off-axis
POSES = [(0.0, 0.0, -0.45), (0.1, 0.0, -0.42), (-0.05, 0.1, -0.55), (0.08, -0.08, -0.6), (0.0, 0.12, -0.38)]
H = 1e-3


@pytest.fixture(scope="module")
def model():
    return DeltaMultibodyModel(P)


def test_assembly_closes_every_chain_and_places_the_platform_by_fk(model):
    rng = np.random.default_rng(21)
    for p in POSES:
        theta = inverse_kinematics(P, p)
        model.assemble(theta, rng.normal(0, 1, 3))
        assert model.closure_error < 1e-15
        np.testing.assert_allclose(model.platform_position, p, atol=1e-15)
        np.testing.assert_allclose(model.theta, theta, atol=0)
        # the rates satisfy the closures: the platform moves as Jx omega (eq. 8-9)
        np.testing.assert_allclose(model.platform_velocity, jacobian(P, theta) @ model.omega, atol=1e-14)


def test_energies_are_the_rigid_body_formulas():
    # thin rods (radius 10 um): each rod's kinetic energy is m v_c^2/2 + (m lb^2/12) |d(b/lb)/dt|^2/2
    rho = 1e-5
    thin = DeltaMultibodyModel(P, MultibodyOptions(rod_radius=rho))
    rng = np.random.default_rng(22)
    for p in POSES:
        theta, w = inverse_kinematics(P, p), rng.normal(0, 1, 3)
        thin.assemble(theta, w)
        # gravity acts at each rod's midpoint: the uniform-rod lumping's potential, exactly
        assert thin.potential_energy == pytest.approx(potential_energy(PU, theta), abs=1e-13)
        # two point masses m/2 at the ends have rotational inertia m lb^2/4 about the midpoint; the rod m lb^2/12
        _, c, _ = constraint_matrices(P, theta, forward_kinematics(P, theta))
        bdot = jacobian(P, theta) @ w + c * w[:, None]
        surplus = 0.5 * P.m_l * (P.lb ** 2 / 6 - rho ** 2 / 4) * np.sum(bdot ** 2) / P.lb ** 2
        assert thin.kinetic_energy == pytest.approx(kinetic_energy(PU, theta, w) - surplus, rel=1e-10)


def test_holding_torque_is_the_uniform_rod_formula_not_the_papers(model):
    differences = []
    for p in POSES:
        theta = inverse_kinematics(P, p)
        tau = model.rigid_inverse_dynamics(theta, np.zeros(3), np.zeros(3))
        np.testing.assert_allclose(tau, holding_torque(PU, theta), atol=1e-13)
        differences.append(np.abs(holding_torque(P, theta) - tau))
    # the paper's 2/3 lumping misses the true holding torque by up to ~0.04 N*m at these poses
    assert 0.03 < np.max(differences) < 0.05


def test_rigid_inverse_dynamics_balances_power_along_the_star(model):
    # tau . omega = d(T + V)/dt along the reference motion, T and V from MuJoCo at assembled states
    plan = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
    ref = Reference(P, plan, JointPlan.from_cartesian(P, plan, 10), "combined", "hold")

    def energy(t):
        r = ref(t)
        model.assemble(r.theta, r.omega)
        return model.total_energy

    dt, checked = 1e-4, 0
    for t in np.linspace(0.3, 9.5, 12):
        r = ref(t)
        tau = model.rigid_inverse_dynamics(r.theta, r.omega, r.alpha)
        power = float(tau @ r.omega)
        de_dt = (energy(t + dt) - energy(t - dt)) / (2 * dt)
        assert power == pytest.approx(de_dt, rel=1e-5, abs=1e-8)
        checked += abs(power) > 1e-3
    assert checked >= 6          # most instants carry real power
    # and it is not the lumped model's: the rods' rotational inertia differs (m lb^2/12 vs m lb^2/4)
    r = ref(2.0)
    assert np.max(np.abs(model.rigid_inverse_dynamics(r.theta, r.omega, r.alpha)
                         - inverse_dynamics(PU, r.theta, r.omega, r.alpha))) > 1e-4


def _hold(model, theta, tau, duration):
    model.assemble(theta)
    drift = closure = 0.0
    for _ in range(int(round(duration / H))):
        model.step(tau, H)
        drift = max(drift, float(np.max(np.abs(model.theta - theta))))
        closure = max(closure, model.closure_error)
    return drift, closure


def test_holds_still_at_five_poses_under_the_uniform_rod_torque(model):
    for p in POSES:
        theta = inverse_kinematics(P, p)
        drift, closure = _hold(model, theta, holding_torque(PU, theta), 0.5)
        assert drift < 1e-6, f"pose {p}: drifted {drift:.3g} rad in 0.5 s"
        assert closure < 1e-8
        assert model.warnings() == {}
    # the paper's holding torque does not hold it: 0.03 N*m off moves the arms within 0.1 s
    theta = inverse_kinematics(P, POSES[2])
    drift, _ = _hold(model, theta, holding_torque(P, theta), 0.1)
    assert drift > 1e-4


def _energy_deviation(options, duration=0.25):
    model = DeltaMultibodyModel(P, options)
    theta0 = inverse_kinematics(P, [0.03, -0.02, -0.47])
    model.assemble(theta0, [0.5, -0.3, 0.2])
    e0, dev = model.total_energy, []
    for _ in range(int(round(duration / H))):
        model.step(np.zeros(3), H)
        dev.append(model.total_energy - e0)
    return np.array(dev) / abs(e0), float(np.max(np.abs(model.theta - theta0)))


def test_energy_with_zero_torque_is_conserved_to_the_constraint_softness():
    # the arms fall and swing through ~1.9 rad in 0.25 s; RK4 at 0.1 ms with closures of time constant 0.2 ms
    dev, moved = _energy_deviation(MultibodyOptions())
    assert moved > 1.0
    # measured 3.1e-6 (the energy held in the stiff closures while they are violated); margin 3x
    assert np.max(np.abs(dev)) < 1e-5
    assert np.max(dev) < 1e-10          # the closures never create energy: they store and give back
    # the deviation is a discretisation effect: the closure violation scales with (time constant)^2,
    # so halving the step and the time constant divides it by ~4 (measured 4.2)
    fine, _ = _energy_deviation(MultibodyOptions(timestep=5e-5, solref=(1e-4, 1.0)))
    assert np.max(np.abs(fine)) < np.max(np.abs(dev)) / 3.0


def _closed_loop(params, ref, gains, stop_time):
    model = DeltaMultibodyModel(params)
    n = int(round(stop_time / gains.sample_time))
    model.assemble(ref(0.0).theta)
    state, theta, tau_out, closure, turn = PIDState(), [], [], 0.0, 0.0
    for k in range(n + 1):
        r = ref(k * gains.sample_time)
        tau, next_state = pid_step(gains, state, r.theta - model.theta, r.tau_ff)
        theta.append(model.theta)
        tau_out.append(tau)
        if k < n:
            state = next_state
            model.step(tau, gains.sample_time)
            closure, turn = max(closure, model.closure_error), max(turn, model.platform_rotation)
    return np.array(theta), np.array(tau_out), closure, turn, model.warnings()


def test_star_closed_loop_keeps_the_chains_closed_and_tracks_like_the_uniform_rod_lumping():
    # PID at 1 ms, plant stepped every 1 ms with the torque held (the paper's 0.5 ms PID diverges on that plant)
    gains = PIDGains(sample_time=1e-3)
    plan = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
    ref = Reference(P, plan, JointPlan.from_cartesian(P, plan, 10), "combined", "hold")
    theta, tau, closure, turn, warnings = _closed_loop(P, ref, gains, 1.5)
    assert closure < 1e-6 and turn < 1e-6 and warnings == {}
    paper, uniform = simulate(P, ref, gains, 1.5), simulate(PU, ref, gains, 1.5)
    peak = np.max(np.abs(paper["theta_ref"] - theta), axis=0)
    peak_paper = np.max(np.abs(paper["theta_ref"] - paper["theta"]), axis=0)
    assert np.all(peak < 2.0 * peak_paper) and np.all(peak > 0.5 * peak_paper)     # same order
    # statics dominate this slow motion: the multibody loop is closer to the uniform-rod lumped loop
    # than to the paper's lumping (measured 9.5e-5 vs 2.9e-4 rad); what is left is the rods' true
    # rotational inertia (m lb^2/12, against m lb^2/4 for two end masses)
    off_uniform = np.max(np.abs(theta - uniform["theta"]))
    off_paper = np.max(np.abs(theta - paper["theta"]))
    assert off_uniform < off_paper / 2.0
    assert np.max(np.abs(tau - uniform["tau"])) < np.max(np.abs(tau - paper["tau"]))


# -- the FMU -------------------------------------------------------------------------------------
TORQUES = [f"motor_torque_{i}" for i in (1, 2, 3)]
PHI = [f"Joint_{i}.phi" for i in (1, 2, 3)]
PHI_DOT = [f"Joint_{i}.phi_dot" for i in (1, 2, 3)]
TCP = ["tcp_x", "tcp_y", "tcp_z"]


@pytest.fixture(scope="module")
def multibody_fmu(fmu_paths):
    """DeltaMultibody.fmu as delta-cosim build makes it (private package, loader shim): what users load."""
    return fmu_paths["DeltaMultibody"]


def _si_factors(path):
    """Variable name -> factor to SI, read from the FMU's own UnitDefinitions."""
    md = read_model_description(str(path))
    units = {u.name: u.baseUnit for u in md.unitDefinitions}
    return {v.name: units[v.unit].factor for v in md.modelVariables if v.unit}, units, md


def test_fmu_validates_and_declares_a_vendor_interface(multibody_fmu):
    assert validate_fmu(str(multibody_fmu)) == []
    factors, units, md = _si_factors(multibody_fmu)
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False
    assert md.coSimulation.canGetAndSetFMUstate is False
    assert float(md.defaultExperiment.stepSize) == 1e-3
    assert units["deg"].rad == 1 and units["deg"].factor == pytest.approx(math.pi / 180, rel=1e-15)
    assert (units["N.mm"].kg, units["N.mm"].m, units["N.mm"].s, units["N.mm"].factor) == (1, 2, -2, 1e-3)
    assert (units["mm"].m, units["mm"].factor) == (1, 1e-3)
    assert all(u.offset == 0 for u in units.values())
    by_name = {v.name: v for v in md.modelVariables}
    assert [by_name[n].causality for n in TORQUES] == ["input"] * 3
    assert {by_name[n].unit for n in TORQUES} == {"N.mm"} and {by_name[n].unit for n in PHI} == {"deg"}
    assert {by_name[n].declaredType.name for n in TCP} == {"Position"}
    for v in md.modelVariables:
        if v.causality in ("input", "output", "parameter"):
            assert v.unit in units, f"{v.name} has no declared unit"


def _open(path, phi_start_deg=None, payload=None):
    fmu = Fmu(path, "vendor")
    fmu.instantiate(0.0)
    if phi_start_deg is not None:
        for i, v in enumerate(phi_start_deg):
            fmu.set(f"Joint_{i + 1}.phi_start", float(v))
    if payload is not None:
        fmu.set("payload_mass", payload)
    fmu.exit_initialization()
    return fmu


def test_fmu_outputs_are_the_model_si_values_converted(multibody_fmu):
    factors, _, _ = _si_factors(multibody_fmu)
    names = PHI + PHI_DOT + TCP + ["closure_error"]
    phi0 = np.degrees(inverse_kinematics(P, POSES[3]))                       # deg, as a vendor user sets it
    rng = np.random.default_rng(23)
    tau_nmm = holding_torque(PU, np.radians(phi0)) * 1e3 + rng.normal(0, 50.0, (150, 3))
    # the in-process model gets the same values converted to SI with the FMU's declared factors
    model = DeltaMultibodyModel(P)
    model.assemble(phi0 * factors["Joint_1.phi_start"])
    with _open(multibody_fmu, phi0) as fmu:
        outs, ins = fmu.refs(names), fmu.refs(TORQUES)
        for k in range(150):
            fmu.set_reals(ins, list(tau_nmm[k]))
            fmu.do_step(k * H, H)
            model.step(tau_nmm[k] * factors["motor_torque_1"], H)
            got = np.array(fmu.get_reals(outs)) * np.array([factors[n] for n in names])
            want = np.concatenate([model.theta, model.omega, model.platform_position, [model.closure_error]])
            np.testing.assert_allclose(got, want, rtol=1e-15, atol=0)      # one rounding per conversion
        energy = fmu.get("mechanical_energy")
    assert energy == model.total_energy
    assert np.max(np.abs(model.theta - np.radians(phi0))) > 1e-3          # the torques really moved it


def test_fmu_holds_still_under_the_uniform_rod_torque_in_n_mm(multibody_fmu):
    theta0 = inverse_kinematics(P, POSES[1])
    tau_nmm = holding_torque(PU, theta0) * 1e3
    with _open(multibody_fmu, np.degrees(theta0)) as fmu:
        phi0 = np.array(fmu.get_reals(fmu.refs(PHI)))
        np.testing.assert_allclose(phi0, np.degrees(theta0), rtol=1e-15)
        np.testing.assert_allclose(fmu.get_reals(fmu.refs(TCP)), np.array(POSES[1]) * 1e3, atol=1e-12)
        drift = 0.0
        for k in range(500):
            fmu.set_reals(fmu.refs(TORQUES), list(tau_nmm))
            fmu.do_step(k * H, H)
            drift = max(drift, float(np.max(np.abs(np.array(fmu.get_reals(fmu.refs(PHI))) - phi0))))
    assert np.radians(drift) < 1e-6


def test_fmu_payload_adds_to_the_platform(multibody_fmu):
    heavy = RobotParameters(payload=0.1, passive_link_split="uniform_rod")
    theta0 = inverse_kinematics(P, POSES[0])
    with _open(multibody_fmu, np.degrees(theta0), payload=0.1) as fmu:
        for k in range(200):
            fmu.set_reals(fmu.refs(TORQUES), list(holding_torque(heavy, theta0) * 1e3))
            fmu.do_step(k * H, H)
        drift = np.max(np.abs(np.array(fmu.get_reals(fmu.refs(PHI))) - np.degrees(theta0)))
    assert np.radians(drift) < 1e-6


def test_fmu_refuses_another_communication_step(multibody_fmu):
    with _open(multibody_fmu) as fmu:
        with pytest.raises(FmuError, match="fixed communication step") as err:
            fmu.do_step(0.0, 5e-4)
    assert "fmi2DoStep" in str(err.value)


def test_fmu_nan_torque_fails_the_step_naming_it(multibody_fmu):
    with _open(multibody_fmu) as fmu:
        fmu.do_step(0.0, H)
        fmu.set("motor_torque_2", float("nan"))
        with pytest.raises(FmuError) as err:
            fmu.do_step(H, H)
    assert "motor_torque_2" in str(err.value) and "t = 0.001 s" in str(err.value)


def test_fmu_non_finite_start_angle_fails_initialisation(multibody_fmu):
    with Fmu(multibody_fmu, "vendor") as fmu:
        fmu.instantiate(0.0)
        fmu.set("Joint_2.phi_start", float("inf"))
        with pytest.raises(FmuError, match="Joint_2.phi_start"):
            fmu.exit_initialization()
