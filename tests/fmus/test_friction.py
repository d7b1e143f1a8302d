"""Joint friction (components.friction) in every plant: DeltaPlant (Python), DeltaPlantNative (C, co-simulation
and FMI 3.0) and DeltaMultibody (MuJoCo), each FMU driven through our master's FMI wrapper."""
import math

import numpy as np
import pytest
from scipy.linalg import expm

from components.analysis import linearise_coupled
from components.dynamics import holding_torque, total_energy
from components.friction import JointFriction, stable_substeps
from components.kinematics import inverse_kinematics
from components.parameters import ParameterError, RobotParameters
from components.plant import ScalarModel, friction_rk4
from orchestrator.fmi.factory import open_fmu
from orchestrator.system.scenario import DEFAULT_SCENARIO

H = 5e-4
P = RobotParameters()
THETA0 = inverse_kinematics(P, [0.03, -0.02, -0.47])
B = (0.02, 0.03, 0.015)      # N*m*s/rad
FC = (0.02, 0.03, 0.025)     # N*m
V3 = lambda name: [f"{name}[{i}]" for i in (1, 2, 3)]  # noqa: E731
LUMPED = ("DeltaPlant", "DeltaPlantNative", "DeltaPlantNative3")


def _set_friction(fmu, b, fc, smoothing=None):
    for i in range(3):
        fmu.set(f"friction_viscous[{i + 1}]", float(b[i]))
        fmu.set(f"friction_coulomb[{i + 1}]", float(fc[i]))
    if smoothing is not None:
        fmu.set("friction_smoothing", smoothing)


def _run(path, tau, steps, b=(0.0,) * 3, fc=(0.0,) * 3, theta0=THETA0, omega0=(0.0,) * 3):
    """(theta, omega) after each of ``steps`` steps of H under the constant torque ``tau`` (N*m)."""
    with open_fmu(path, "plant") as fmu:
        fmu.instantiate(0.0)
        for i in range(3):
            fmu.set(f"theta0[{i + 1}]", float(theta0[i]))
            fmu.set(f"omega0[{i + 1}]", float(omega0[i]))
        _set_friction(fmu, b, fc)
        fmu.exit_initialization()
        write, read = fmu.writer(V3("tau")), fmu.reader(V3("theta") + V3("omega"))
        out = []
        for k in range(steps):
            write([float(v) for v in tau])
            fmu.do_step(k * H, H)
            out.append(read())
    out = np.array(out)
    return out[:, :3], out[:, 3:]


def test_friction_rk4_without_friction_is_the_plain_rk4_bit_for_bit():
    model = ScalarModel(P)
    plain, rubbing = model.rk4_floats, friction_rk4(model, JointFriction())
    state = [*map(float, THETA0), 0.3, -0.2, 0.1]
    for k in range(200):
        tau = [0.4 * math.sin(0.05 * k + j) + 0.6 for j in range(3)]
        a = plain(*state, *tau, H, 1, None)
        assert rubbing(*state, *tau, H, 1, None) == a
        state = list(a)


def test_friction_is_validated_and_its_stiffness_subdivides_the_step():
    for bad in (dict(viscous=(0.0, -1.0, 0.0)), dict(coulomb=(0.0, 0.0, math.inf)), dict(smoothing=0.0)):
        with pytest.raises(ParameterError, match=next(iter(bad))[:4]):
            JointFriction(**bad)
    stiff = JointFriction(coulomb=(1.0, 0.0, 0.0), smoothing=1e-3)   # slope 1000 N*m*s/rad at rest
    n = stable_substeps(stiff, P.I_eq, H)
    assert n > 1 and H * 1000.0 / P.I_eq / n <= 2.0 < H * 1000.0 / P.I_eq / (n - 1)
    assert stable_substeps(JointFriction(), P.I_eq, H, 3) == 3


@pytest.mark.parametrize("name", LUMPED)
def test_zero_torque_with_friction_dissipates_what_friction_takes(fmu_paths, name):
    """Falling from rest under gravity with zero torque: the energy never increases, and what it loses is the
    work of friction, the integral of (b omega + fc tanh(omega / omega_s)) . omega over time."""
    friction = JointFriction(B, FC)
    theta, omega = _run(fmu_paths[name], (0.0, 0.0, 0.0), 500, B, FC)
    e = np.array([total_energy(P, th, w) for th, w in zip(theta, omega)])
    e0 = total_energy(P, THETA0, np.zeros(3))
    assert np.max(np.abs(theta[-1] - THETA0)) > 0.3            # a real fall
    assert np.all(np.diff(np.concatenate([[e0], e])) <= 1e-9 * abs(e0))
    power = np.array([0.0] + [friction.power(*w) for w in omega])
    work = np.sum((power[1:] + power[:-1]) / 2) * H            # trapezoid over the steps
    assert work > 1e-3 * abs(e0)
    assert abs((e0 - e[-1]) - work) < 1e-3 * work              # the rest is the rule's error


def test_the_multibody_plant_with_zero_torque_dissipates_what_friction_takes(fmu_paths):
    """DeltaMultibody in its own units (deg, N.mm, N.mm.s/deg): its mechanical energy never rises above the
    start, and what it loses is friction's work (to 2 %: its Coulomb torque is held over each 0.1 ms internal
    step, and the work is summed here on its 1 ms communication steps)."""
    deg = math.pi / 180
    friction = JointFriction(B, FC)
    with open_fmu(fmu_paths["DeltaMultibody"], "plant") as fmu:
        fmu.instantiate(0.0)
        for i in range(3):
            fmu.set(f"Joint_{i + 1}.phi_start", float(THETA0[i]) / deg)
            fmu.set(f"Joint_{i + 1}.friction_viscous", B[i] * 1e3 * deg)
            fmu.set(f"Joint_{i + 1}.friction_coulomb", FC[i] * 1e3)
        fmu.exit_initialization()
        read = fmu.reader([f"Joint_{i}.phi_dot" for i in (1, 2, 3)] + ["mechanical_energy"])
        e0, rows = read()[3], []
        for k in range(250):
            fmu.do_step(k * 1e-3, 1e-3)
            rows.append(read())
    rows = np.array(rows)
    omega, e = rows[:, :3] * deg, rows[:, 3]
    assert np.all(e <= e0 + 1e-10 * abs(e0))
    power = np.array([0.0] + [friction.power(*w) for w in omega])
    work = np.sum((power[1:] + power[:-1]) / 2) * 1e-3
    assert work > 1e-3 * abs(e0)
    assert abs((e0 - e[-1]) - work) < 2e-2 * work


@pytest.mark.parametrize("name", LUMPED)
def test_a_small_displacement_decays_as_the_linearised_model_predicts(fmu_paths, name):
    """Held at THETA0 by its holding torque, joint 1 displaced by 1 mrad with viscous friction alone: the
    motion is exp(A t) of the linearisation M dd'' + B dd' + K dd = 0 (K = d tau_hold / d theta)."""
    b = (0.05, 0.04, 0.06)
    delta0 = np.array([1e-3, 0.0, 0.0])
    theta, _ = _run(fmu_paths[name], holding_torque(P, THETA0), 4000, b, (0.0,) * 3, THETA0 + delta0)
    M, K = linearise_coupled(P, THETA0)
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.linalg.solve(M, K), -np.linalg.solve(M, np.diag(b))]])
    rate = -max(np.linalg.eigvals(A).real)
    times = H * np.arange(1, 4001)
    linear = np.array([(expm(A * t) @ np.concatenate([delta0, np.zeros(3)]))[:3] for t in times[99::100]])
    moved = theta[99::100] - THETA0
    assert np.max(np.abs(moved - linear)) < 0.02 * np.max(np.abs(linear))
    # and it decays at that rate: the envelope after 2 s, against exp(-rate t) of the slowest mode
    late = np.max(np.abs(theta[-400:] - THETA0))
    assert late < np.max(np.abs(linear[-4:])) * 1.05 + 1e-7 and rate > 0.5


def _closed_loop(tmp_path, fmu_dir, name, plant, friction: bool, stop=2.0):
    """The star's joint angles (rad) over ``stop`` s with ``plant``, every FMU but the planner at 1 ms (the
    multibody plant's fixed step), friction B and FC on or off (each plant in its own units)."""
    import orchestrator

    text = DEFAULT_SCENARIO.read_text().replace("stop_time = 10.0", f"stop_time = {stop}")
    text = text.replace('step_size_parameter = "sample_time"', 'step_size_parameter = "sample_time"\nstep_size = 1e-3')
    if plant == "DeltaMultibody":
        scenario = orchestrator.load_scenario("star_multibody").with_times(stop_time=stop)
        if friction:
            deg = math.pi / 180
            values = {f"Joint_{i + 1}.friction_viscous": B[i] * 1e3 * deg for i in range(3)}
            values.update({f"Joint_{i + 1}.friction_coulomb": FC[i] * 1e3 for i in range(3)})
            scenario = scenario.with_parameters("plant", **values)
    else:
        text = text.replace('contract = "plant"', 'contract = "plant"\nstep_size = 1e-3')
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        scenario = orchestrator.load_scenario(path).with_fmu("plant", plant)
        if friction:
            values = {f"friction_viscous[{i + 1}]": B[i] for i in range(3)}
            values.update({f"friction_coulomb[{i + 1}]": FC[i] for i in range(3)})
            scenario = scenario.with_parameters("plant", **values)
    return orchestrator.run(scenario, fmu_dir=fmu_dir).vector("plant.theta")


def test_the_three_plants_agree_with_friction_as_they_do_without(tmp_path, fmu_paths):
    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    runs = {(plant, on): _closed_loop(tmp_path, fmu_dir, f"{plant}{on}", plant, on)
            for plant in ("DeltaPlant", "DeltaPlantNative", "DeltaMultibody") for on in (False, True)}
    for on in (False, True):     # the C plant is the Python one, bit for bit, friction or not
        assert np.array_equal(runs["DeltaPlant", on], runs["DeltaPlantNative", on])
    # the multibody plant is as far from the lumped one with friction as without (measured 0.298 mrad both),
    # while friction moves each of them further than that (0.437 mrad): a plant that ignored it would not agree
    gap = {on: np.max(np.abs(runs["DeltaMultibody", on] - runs["DeltaPlant", on])) for on in (False, True)}
    effect = np.max(np.abs(runs["DeltaPlant", True] - runs["DeltaPlant", False]))
    assert gap[True] < 1.2 * gap[False] < effect, (gap, effect)


def test_the_native_model_exchange_interface_integrates_the_same_friction(tmp_path, fmu_paths):
    """CVode on the C plant's derivatives (friction in them) against its own RK4 at 1 ms, both with friction:
    the same motion to the integrators' accuracy, and not the frictionless one."""
    import orchestrator

    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    values = {f"friction_viscous[{i + 1}]": B[i] for i in range(3)}
    values.update({f"friction_coulomb[{i + 1}]": FC[i] for i in range(3)})
    star = orchestrator.load_scenario(None, stop_time=1.0)
    with_friction = star.with_fmu("plant", "DeltaPlantNative").with_parameters("plant", **values)
    cs = orchestrator.run(with_friction, fmu_dir=fmu_dir).vector("plant.theta")
    me = orchestrator.run(with_friction, plant_interface="model_exchange", fmu_dir=fmu_dir).vector("plant.theta")
    bare = orchestrator.run(star, fmu_dir=fmu_dir).vector("plant.theta")
    assert np.max(np.abs(me - cs)) < 1e-7 < 1e-5 < np.max(np.abs(cs - bare))


@pytest.mark.parametrize("name", LUMPED)
def test_a_friction_too_stiff_to_integrate_is_refused_naming_it(fmu_paths, name):
    from orchestrator.fmi.base import FmuError

    with pytest.raises(FmuError, match=r"friction_coulomb / friction_smoothing = 1e\+08 N\*m\*s/rad at rest is too "
                                       r"stiff for a step of 0.0005 s"):
        _run(fmu_paths[name], (0.0, 0.0, 0.0), 1, (0.0,) * 3, (1e6, 0.0, 0.0))


def test_a_stiff_coulomb_term_is_subdivided_alike_in_both_plants(fmu_paths):
    """fc = 0.5 N*m over omega_s = 1 mrad/s: a slope of 500 N*m*s/rad at rest, some 18 RK4 steps a 0.5 ms step.
    The C and the Python plant subdivide alike (bit for bit), and the fall still only loses energy."""
    stiff = JointFriction(coulomb=(0.5, 0.5, 0.5), smoothing=1e-3)
    assert stable_substeps(stiff, P.I_eq, H) > 10
    runs = {}
    for name in ("DeltaPlant", "DeltaPlantNative"):
        with open_fmu(fmu_paths[name], "plant") as fmu:
            fmu.instantiate(0.0)
            for i in range(3):
                fmu.set(f"theta0[{i + 1}]", float(THETA0[i]))
            _set_friction(fmu, (0.0,) * 3, (0.5,) * 3, 1e-3)
            fmu.exit_initialization()
            write, read = fmu.writer(V3("tau")), fmu.reader(V3("theta") + V3("omega"))
            rows = []
            for k in range(400):
                write([0.0, 0.0, 0.0])
                fmu.do_step(k * H, H)
                rows.append(read())
        runs[name] = np.array(rows)
    assert np.array_equal(runs["DeltaPlant"], runs["DeltaPlantNative"])
    out = runs["DeltaPlant"]
    e = np.array([total_energy(P, row[:3], row[3:]) for row in out])
    assert np.all(np.diff(e) <= 1e-9 * abs(e[0])) and np.max(np.abs(out[:, :3] - THETA0)) > 0.05
