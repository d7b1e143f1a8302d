"""DeltaPlantElastic.fmu (components.elastic): the physics of a two-mass drive per joint, checked on the FMU itself
through our master's FMI wrapper and through whole co-simulations."""
import numpy as np
import pytest

from components.dynamics import holding_torque
from components.elastic import ElasticDrive, ElasticModel
from components.elastic_analysis import natural_frequency, stiffness_for
from components.kinematics import inverse_kinematics
from components.parameters import RobotParameters
from components.planner import PlannerSettings
from orchestrator.fmi.factory import open_fmu

H = 5e-4
P = RobotParameters()
FIRST = inverse_kinematics(P, PlannerSettings().waypoint_array()[0])    # the star's first point, rad
V3 = lambda name: [f"{name}[{i}]" for i in (1, 2, 3)]  # noqa: E731


def _plant(path, theta0, **params):
    fmu = open_fmu(path, "plant")
    fmu.instantiate(0.0)
    for i in range(3):
        fmu.set(f"theta0[{i + 1}]", float(theta0[i]))
    for name, values in params.items():
        for i, v in enumerate(values if isinstance(values, (list, tuple)) else [values] * 3):
            fmu.set(f"{name}[{i + 1}]", float(v))
    fmu.exit_initialization()
    return fmu


def _run(fmu, tau, steps, names):
    write, read = fmu.writer(V3("tau")), fmu.reader(names)
    out = []
    for k in range(steps):
        write([float(v) for v in tau])
        fmu.do_step(k * H, H)
        out.append(read())
    return np.array(out)


def test_static_deflection_is_the_holding_torque_over_the_stiffness(fmu_paths):
    """Held still under gravity by the holding torque: the arms stay, and the twist theta_m - theta is
    tau_hold / k, at two stiffnesses."""
    hold = holding_torque(P, FIRST)
    for k in (300.0, 5000.0):
        with _plant(fmu_paths["DeltaPlantElastic"], FIRST, joint_stiffness=k) as fmu:
            out = _run(fmu, hold, 400, V3("theta") + V3("theta_motor"))
        np.testing.assert_allclose(out[:, :3], np.tile(FIRST, (400, 1)), atol=1e-12)
        np.testing.assert_allclose(out[-1, 3:] - out[-1, :3], hold / k, rtol=1e-9)


def test_energy_is_conserved_without_damping_friction_or_torque(fmu_paths):
    """From a twisted start (a 5 ms torque pulse on the motors), zero damping and friction:
    - with zero torque the arms fall; over the 0.4 s before they leave the workspace the mechanical energy
      (kinetic + potential + spring) drifts by less than 2e-6 relative (measured 4.9e-7: RK4 at 0.5 ms through
      a violent fall, as DeltaPlant's 2e-7 in 0.25 s; a missing or wrong term drifts by far more);
    - with the holding torque held (its work is -tau . theta_m) the arms and motors ring about the start; over
      1 s energy minus that work drifts by less than 1e-6 relative (measured 3.7e-7: RK4's own damping of the
      ringing, about (omega h)^6 / 144 of the 64 Hz motor-arm mode's energy a step)."""
    hold = holding_torque(P, FIRST)
    with _plant(fmu_paths["DeltaPlantElastic"], FIRST, joint_damping=0.0) as fmu:
        _run(fmu, [0.5, -0.4, 0.3], 10, ["energy"])
        free = _run(fmu, [0.0, 0.0, 0.0], 800, ["energy", *V3("theta")])
    e = free[:, 0]
    assert np.max(np.abs(e - e[0])) / abs(e[0]) < 2e-6
    assert np.max(np.abs(free[:, 1:4] - FIRST)) > 0.1                      # a real fall
    with _plant(fmu_paths["DeltaPlantElastic"], FIRST, joint_damping=0.0) as fmu:
        _run(fmu, hold + np.array([0.5, -0.4, 0.3]), 10, ["energy"])
        held = _run(fmu, hold, 2000, ["energy", *V3("theta"), *V3("theta_motor")])
    conserved = held[:, 0] - held[:, 4:7] @ hold
    assert np.max(np.abs(conserved - conserved[0])) / abs(conserved[0]) < 1e-6
    assert np.max(np.abs(held[:, 1:4] - FIRST)) > 1e-3                     # it rings


@pytest.mark.parametrize("f1", [10.0, 30.0, 80.0])
def test_the_natural_frequency_is_that_of_the_locked_rotor_linearisation(f1):
    """Motors held (a huge motor inertia), no damping, the holding torque on: arms displaced 10 urad along the
    lowest mode of M_arm^-1 (K_g + diag(k)) from the star's first point ring at that mode's f1, to 1 %, in the
    model the FMU steps (ElasticModel.rk4 at the substeps it picks)."""
    from components.analysis import linearise_coupled
    from components.elastic import arm_mass_matrix

    k = stiffness_for(P, f1, FIRST)
    drive = ElasticDrive((k,) * 3, (0.0,) * 3, (1e6,) * 3)
    assert natural_frequency(P, drive, FIRST) == pytest.approx(f1, rel=1e-9)
    _, gravity = linearise_coupled(P, FIRST)
    w2, modes = np.linalg.eig(np.linalg.solve(arm_mass_matrix(P, FIRST), gravity + np.diag([k] * 3)))
    shape = np.real(modes[:, int(np.argmin(w2.real))])
    model = ElasticModel(P, drive)
    hold = [float(v) for v in holding_torque(P, FIRST)]
    arms = FIRST + 1e-5 * shape / np.max(np.abs(shape))
    state = [*map(float, arms), 0.0, 0.0, 0.0, *model.equilibrium(FIRST), 0.0, 0.0, 0.0]
    n, x = model.substeps(H), []
    for _ in range(int(20 / f1 / H)):
        state = model.rk4(state, hold, H, n)
        x.append(state[0] - FIRST[0])
    x = np.array(x) - np.mean(x)
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    t = (up + (-x[up] / (x[up + 1] - x[up]))) * H
    assert (len(t) - 1) / (t[-1] - t[0]) == pytest.approx(f1, rel=0.01)


def test_the_stiff_limit_is_the_rigid_plant(tmp_path, fmu_paths):
    """motor_inertia = DeltaPlant's I_m and k = 1e7 N*m/rad: the star over 3 s equals DeltaPlant's to 1e-6 rad
    (some 90 RK4 steps a step: a test, not a default)."""
    import orchestrator

    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    star = orchestrator.load_scenario(None, stop_time=3.0)
    rigid = orchestrator.run(star, fmu_dir=fmu_dir).vector("plant.theta")
    stiff = star.with_fmu("plant", "DeltaPlantElastic").with_parameters(
        "plant", **{f"{n}[{i}]": v for n, v in (("motor_inertia", P.I_m), ("joint_stiffness", 1e7),
                                                 ("joint_damping", 0.0)) for i in (1, 2, 3)})
    r = orchestrator.run(stiff, fmu_dir=fmu_dir)
    assert r.metrics is not None and np.max(np.abs(r.vector("plant.theta") - rigid)) < 1e-6
    assert np.max(np.abs(rigid - rigid[0])) > 0.1                       # the star moved
    model = ElasticModel(P, ElasticDrive((1e7,) * 3, (0.0,) * 3, (P.I_m,) * 3))
    assert model.substeps(H) > 50


def test_the_star_runs_on_the_motor_encoder_and_the_substeps_are_reported(fmu_paths):
    import orchestrator

    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    r = orchestrator.run("star_elastic", stop_time=1.0, fmu_dir=fmu_dir)
    assert max(r.metrics["peak_tracking_error_rad"]) < 0.02
    assert r.metrics["steps"] == 2000
    assert abs(natural_frequency(P, ElasticDrive(), FIRST) - 30.0) < 0.1     # the default drive: f1 = 30 Hz
    twist = r.vector("plant.theta_motor") - r.vector("plant.theta")
    assert np.max(np.abs(twist)) > 1e-4                                  # the springs work


def test_an_arm_side_sensor_is_unstable_as_the_one_joint_model_predicts(fmu_paths):
    """The paper's PID on the arm angle (non-collocated) of the default drive: the one-joint sampled model's pole
    lies outside the unit circle (1.056), and the star on --plant DeltaPlantElastic diverges within 0.2 s; on the
    motor encoder the same model is stable (the integrator's pole, 0.99998), and the star runs (above)."""
    from components.elastic_analysis import sensor_loop_radius
    from components.pid import PAPER_KD, PAPER_KI, PAPER_KP

    import orchestrator

    d = ElasticDrive()
    args = (d.motor_inertia[0], 0.023, d.joint_stiffness[0], d.joint_damping[0], PAPER_KP[0], PAPER_KI[0],
            PAPER_KD[0], H)
    assert sensor_loop_radius(*args, sensor="arm") > 1.01 > 1.0 > sensor_loop_radius(*args, sensor="motor")
    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    with pytest.raises(orchestrator.CosimError, match="DeltaPlantElastic 'plant': step on"):
        orchestrator.run(None, stop_time=1.0, plant="DeltaPlantElastic", fmu_dir=fmu_dir)
