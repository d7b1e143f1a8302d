"""Each FMU alone, built by pythonfmu and driven by fmpy with an explicit step."""
import gc

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from components.cartesian import CartesianPlan, star_waypoints
from components.closed_loop import Reference
from components.dynamics import holding_torque, total_energy
from components.joint_spline import JointPlan
from components.kinematics import inverse_kinematics
from components.parameters import RobotParameters
from components.plant import ScalarModel, state_derivative
from orchestrator.fmi.base import FmuError
from orchestrator.fmi.fmi2_cs import Fmi2CoSimulation as Fmu

H = 5e-4
P = RobotParameters()
SI_UNITS = {"rad", "rad/s", "rad/s^2", "rad/s^3", "m", "m/s", "m/s^2", "s", "kg", "kg*m^2", "N*m", "N*m/rad",
            "N*m/(rad*s)", "N*m*s/rad", "1"}
V3 = lambda name: [f"{name}[{i}]" for i in (1, 2, 3)]  # noqa: E731


@pytest.mark.parametrize("name", ["DeltaPlanner", "DeltaController", "DeltaPlant"])
def test_validation_is_clean_and_state_capability_declared(fmu_paths, name):
    assert validate_fmu(str(fmu_paths[name])) == []
    with Fmu(fmu_paths[name], "x") as fmu:
        assert fmu.capability("canGetAndSetFMUstate")
        for v in fmu.md.modelVariables:
            if v.type == "Real" and v.causality in ("input", "output", "parameter", "calculatedParameter"):
                unit = (v.description or "").rsplit(", ", 1)[-1]
                assert unit in SI_UNITS, f"{v.name}: description {v.description!r} does not end with an SI unit"


@pytest.mark.parametrize("mode", ["combined", "cartesian"])
def test_planner_outputs_equal_components_plan(fmu_paths, mode):
    res = simulate_fmu(str(fmu_paths["DeltaPlanner"]), stop_time=1.0, output_interval=H,
                       start_values={"mode": mode}, output=V3("theta_ref") + V3("omega_ref") + V3("alpha_ref")
                       + ["x_ref", "y_ref", "z_ref"] + V3("tau_ff"))
    plan = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
    ref = Reference(P, plan, JointPlan.from_cartesian(P, plan, 10), mode, "hold")
    assert len(res) == 2001
    for k in range(0, 2001, 7):
        r = ref(res["time"][k])
        for name, want in (("theta_ref", r.theta), ("omega_ref", r.omega), ("alpha_ref", r.alpha),
                           ("tau_ff", r.tau_ff)):
            np.testing.assert_allclose([res[n][k] for n in V3(name)], want, atol=1e-12, err_msg=f"{name} k={k}")
        np.testing.assert_allclose([res["x_ref"][k], res["y_ref"][k], res["z_ref"][k]], r.position, atol=1e-12)


def test_planner_looked_up_steps_read_as_the_plan_evaluated_at_each_time(fmu_paths):
    """Steps on the grid of the first step's size are looked up (README, Speed); a read of every output,
    a read of one output, and a step off the grid all give the plan evaluated at that time, bit for bit."""
    import struct

    from components.planner import PlannerSettings

    names = V3("theta_ref") + V3("omega_ref") + V3("alpha_ref") + ["x_ref", "y_ref", "z_ref"] + V3("tau_ff")
    plan = PlannerSettings().plan()
    want = lambda t: struct.pack("15d", *[v for part in plan.lists(t) for v in part])  # noqa: E731
    with Fmu(fmu_paths["DeltaPlanner"], "planner") as fmu:
        fmu.instantiate(0.0)
        fmu.exit_initialization()
        read = fmu.real_reader(names)
        for k in range(2500):
            fmu.do_step(k * H, H)
            assert struct.pack("15d", *read()) == want(k * H + H), f"k = {k}"
            if k % 250 == 0:
                assert struct.pack("15d", *[fmu.get(n) for n in names]) == want(k * H + H)
        t = 2500 * H + 1e-7           # off the grid: evaluated
        fmu.do_step(t, H)
        assert struct.pack("15d", *read()) == want(t + H)
        fmu.do_step(2600 * H, 2 * H)  # another step size: evaluated
        assert struct.pack("15d", *read()) == want(2600 * H + 2 * H)
        fmu.do_step(2700 * H, H)      # back on the grid
        assert struct.pack("15d", *read()) == want(2700 * H + H)


def _controller(path, **params):
    fmu = Fmu(path, "pid")
    fmu.instantiate(0.0)
    for k, v in params.items():
        fmu.set(k, v)
    fmu.exit_initialization()
    return fmu


def test_controller_equals_hand_computed_pid(fmu_paths):
    kp, ki, kd = (75.0, 75.0, 70.0), (3.05, 4.05, 3.05), (10.0, 15.0, 10.0)
    rng = np.random.default_rng(9)
    refs, meas, ffs = rng.normal(0, 0.1, (50, 3)), rng.normal(0, 0.1, (50, 3)), rng.normal(0, 0.5, (50, 3))
    with _controller(fmu_paths["DeltaController"]) as fmu:
        integ, prev = np.zeros(3), None
        for k in range(50):
            fmu.set_reals(fmu.refs(V3("theta_ref") + V3("theta") + V3("tau_ff")),
                          list(refs[k]) + list(meas[k]) + list(ffs[k]))
            tau = fmu.get_reals(fmu.refs(V3("tau")))
            e = refs[k] - meas[k]
            integ = integ + e * H
            d = np.zeros(3) if prev is None else (e - prev) / H
            prev = e
            want = np.array(kp) * e + np.array(ki) * integ + np.array(kd) * d + ffs[k]
            np.testing.assert_allclose(tau, want, rtol=1e-12, atol=1e-12)
            fmu.do_step(k * H, H)


def test_controller_whole_writes_and_reads_equal_piecewise_ones(fmu_paths):
    """The master's write of every input in order and its read of tau (the controller's own fast path) give
    bit for bit what writes of one vector at a time, in another order, and reads of one element at a time
    give (BlockReals' way), fresh or held, whatever is read between."""
    rng = np.random.default_rng(4)
    with _controller(fmu_paths["DeltaController"]) as fast, Fmu(fmu_paths["DeltaController"], "pid2") as plain:
        plain.instantiate(0.0)
        plain.exit_initialization()
        inputs = fast.refs(V3("theta_ref") + V3("theta") + V3("tau_ff"))
        for k in range(60):
            values = [float(v) for v in rng.normal(0, 0.1, 9)]
            if k % 7 != 3:                                    # some steps set nothing: tau is held
                fast.set_reals(inputs, values)
                for name, part in (("tau_ff", values[6:]), ("theta", values[3:6]), ("theta_ref", values[:3])):
                    plain.set_reals(plain.refs(V3(name)), part)
            want = [plain.get_reals(plain.refs([f"tau[{j}]"]))[0] for j in (1, 2, 3)]
            assert fast.get_reals(fast.refs(V3("tau"))) == want
            assert fast.get_reals(fast.refs(V3("tau"))) == want      # twice: the same sample
            fast.do_step(k * H, H)
            plain.do_step(k * H, H)
            assert fast.get_reals(fast.refs(V3("tau"))) == plain.get_reals(plain.refs(V3("tau")[::-1]))[::-1]


def test_controller_output_is_calculated_in_initialisation_mode(fmu_paths):
    """tau is initial = calculated: read in initialisation mode it is the first sample's PID of the inputs
    and parameters set so far (I_0 = e h, D_0 = 0), the same value after leaving it, held after the step."""
    ref, meas, ff = [0.3, 0.2, 0.1], [0.25, 0.22, 0.1], [0.5, -0.5, 0.0]
    e = np.subtract(ref, meas)
    want = np.array([75.0, 50.0, 70.0]) * e + np.array([3.05, 4.05, 3.05]) * e * H + ff
    with Fmu(fmu_paths["DeltaController"], "pid") as fmu:
        fmu.instantiate(0.0)
        fmu.set("Kp[2]", 50.0)
        fmu.set_reals(fmu.refs(V3("theta_ref") + V3("theta") + V3("tau_ff")), ref + meas + ff)
        np.testing.assert_allclose(fmu.get_reals(fmu.refs(V3("tau"))), want, rtol=1e-12, atol=1e-15)
        fmu.exit_initialization()
        np.testing.assert_allclose(fmu.get_reals(fmu.refs(V3("tau"))), want, rtol=1e-12, atol=1e-15)
        fmu.do_step(0.0, H)
        np.testing.assert_allclose(fmu.get_reals(fmu.refs(V3("tau"))), want, rtol=1e-12, atol=1e-15)


def test_controller_declares_direct_feedthrough(fmu_paths):
    with Fmu(fmu_paths["DeltaController"], "pid") as fmu:
        deps = {u.variable.name: sorted(v.name for v in u.dependencies) for u in fmu.md.outputs}
    assert deps["tau[2]"] == ["tau_ff[2]", "theta[2]", "theta_ref[2]"]


def test_controller_refuses_another_step_size(fmu_paths):
    with _controller(fmu_paths["DeltaController"]) as fmu:
        with pytest.raises(FmuError, match="differs from sample_time") as err:
            fmu.do_step(0.0, 1e-3)
    assert "fmi2DoStep" in str(err.value) and "t = 0 s" in str(err.value)


def _plant(path, theta0, **params):
    fmu = Fmu(path, "plant")
    fmu.instantiate(0.0)
    for i, v in enumerate(theta0):
        fmu.set(f"theta0[{i + 1}]", float(v))
    for k, v in params.items():
        fmu.set(k, v)
    fmu.exit_initialization()
    return fmu


THETA0 = inverse_kinematics(P, [0.03, -0.02, -0.47])


def _run_plant(fmu, tau, steps):
    out = []
    for k in range(steps):
        fmu.set_reals(fmu.refs(V3("tau")), list(tau))
        fmu.do_step(k * H, H)
        out.append(fmu.get_reals(fmu.refs(V3("theta") + V3("omega") + ["x", "y", "z"])))
    return np.array(out)


def test_plant_holds_still_under_holding_torque(fmu_paths):
    with _plant(fmu_paths["DeltaPlant"], THETA0) as fmu:
        out = _run_plant(fmu, holding_torque(P, THETA0), 400)
    np.testing.assert_allclose(out[:, :3], np.tile(THETA0, (400, 1)), atol=1e-12)
    np.testing.assert_allclose(out[-1, 6:], [0.03, -0.02, -0.47], atol=1e-12)


def test_plant_falls_as_components_predict_and_conserves_energy(fmu_paths):
    with _plant(fmu_paths["DeltaPlant"], THETA0) as fmu:
        out = _run_plant(fmu, [0.0, 0.0, 0.0], 500)
    sol = solve_ivp(lambda t, y: state_derivative(P, y, np.zeros(3)), (0, 0.25),
                    np.concatenate([THETA0, np.zeros(3)]), method="DOP853", rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(out[-1, :3], sol.y[:3, -1], atol=1e-7)   # rad
    np.testing.assert_allclose(out[-1, 3:6], sol.y[3:, -1], atol=1e-5)  # rad/s, after a violent fall
    assert np.max(np.abs(out[-1, :3] - THETA0)) > 0.3   # a real fall
    e = [total_energy(P, row[:3], row[3:6]) for row in out]
    # RK4 at 0.5 ms drifts ~2e-7 relative through this violent fall; a wrong model drifts by far more
    assert np.max(np.abs(np.array(e) - e[0])) / abs(e[0]) < 1e-6


@pytest.mark.parametrize("substeps", [1, 3])
def test_plant_steps_exactly_as_the_model_methods_do(fmu_paths, substeps):
    """The FMU's step (the model's float functions, no conversions) gives bit for bit what ScalarModel.rk4_step
    and ScalarModel.position give, step after step, under a torque that changes every step."""
    model = ScalarModel(P)
    tau0 = holding_torque(P, THETA0)
    theta, omega = [float(v) for v in THETA0], [0.0, 0.0, 0.0]
    names = V3("theta") + V3("omega") + ["x", "y", "z"]
    with _plant(fmu_paths["DeltaPlant"], THETA0, substeps=substeps) as fmu:
        read = fmu.real_reader(names)
        for k in range(300):
            tau = [float(v) + 0.4 * np.sin(0.05 * k + j) for j, v in enumerate(tau0)]
            fmu.set_reals(fmu.refs(V3("tau")), tau)
            fmu.do_step(k * H, H)
            theta, omega = model.rk4_step(theta, omega, tau, H, substeps)
            assert read() == fmu.get_reals(fmu.refs(names)) == [*theta, *omega, *model.position(theta)]
    assert max(abs(a - b) for a, b in zip(theta, THETA0)) > 1e-3      # it moved


@pytest.mark.parametrize("name", ["DeltaPlanner", "DeltaController", "DeltaPlant"])
def test_rollback_replays_identically(fmu_paths, name):
    with Fmu(fmu_paths[name], "x") as fmu:
        fmu.instantiate(0.0)
        if name == "DeltaPlant":
            for i, v in enumerate(THETA0):
                fmu.set(f"theta0[{i + 1}]", float(v))
        fmu.exit_initialization()
        outs = fmu.refs([v.name for v in fmu.md.modelVariables if v.causality == "output"])
        ins = fmu.refs([v.name for v in fmu.md.modelVariables if v.causality == "input"])
        rng = np.random.default_rng(10)
        inputs = rng.normal(0, 0.05, (200, len(ins))) + (np.tile(THETA0, 3)[:len(ins)] if name == "DeltaController"
                                                        else 0.0)

        def steps(k0, k1):
            got = []
            for k in range(k0, k1):
                if ins:
                    fmu.set_reals(ins, list(inputs[k]))
                got.append(fmu.get_reals(outs))
                fmu.do_step(k * H, H)
            got.append(fmu.get_reals(outs))
            return got

        steps(0, 100)
        state = fmu.get_state()
        first = steps(100, 200)
        fmu.set_state(state)
        second = steps(100, 200)
        fmu.free_state(state)
    assert first == second
    assert first[0] != first[-1]


def test_instances_are_independent(fmu_paths):
    with _plant(fmu_paths["DeltaPlant"], THETA0) as a, _plant(fmu_paths["DeltaPlant"], THETA0) as b:
        out_a = _run_plant(a, holding_torque(P, THETA0) + 0.05, 50)
        out_b = _run_plant(b, holding_torque(P, THETA0), 50)
    assert np.max(np.abs(out_a[:, :3] - THETA0)) > 1e-4
    np.testing.assert_allclose(out_b[:, :3], np.tile(THETA0, (50, 1)), atol=1e-12)


def _vm_rss_kib() -> int:
    """Current resident set size (not the process peak, which cannot show growth after an earlier peak)."""
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) for line in fh if line.startswith("VmRSS:"))


@pytest.mark.parametrize("name", ["DeltaPlanner", "DeltaController", "DeltaPlant"])
def test_instantiate_and_free_100_times(fmu_paths, name):
    """100 instantiate/initialise/step/terminate/free cycles: current RSS grows by well under what one
    more extraction or library load per cycle would cost (megabytes). pythonfmu 0.7 itself keeps
    32-46 KiB a cycle (docs/reliability.md); the bound is 100 KiB a cycle."""
    def cycle():
        with Fmu(fmu_paths[name], "cycle") as fmu:
            fmu.instantiate(0.0)
            if name == "DeltaPlant":
                for i, v in enumerate(THETA0):
                    fmu.set(f"theta0[{i + 1}]", float(v))
            fmu.exit_initialization()
            for k in range(10):
                fmu.do_step(k * H, H)

    for _ in range(10):
        cycle()
    gc.collect()
    rss0 = _vm_rss_kib()
    for _ in range(100):
        cycle()
    gc.collect()
    grown_kib = _vm_rss_kib() - rss0
    assert grown_kib < 10_000, f"current RSS grew by {grown_kib} KiB over 100 cycles of {name}"


@pytest.mark.parametrize("params,match", [
    ({"waypoints": "0,0,-0.45;0,0,-0.9"}, "out of reach"),
    ({"waypoints": "0,0,-0.45;0.1,oops,-0.45"}, "oops"),
    ({"mode": "joint"}, "joint"),
    ({"la": 0.0}, "la=0.0"),
    ({"speed": -1.0}, "speed=-1.0"),
    ({"ends": "free"}, "free"),
])
def test_planner_bad_parameters_fail_initialisation(fmu_paths, params, match):
    with Fmu(fmu_paths["DeltaPlanner"], "planner") as fmu:
        fmu.instantiate(0.0)
        for k, v in params.items():
            fmu.set(k, v)
        with pytest.raises(FmuError, match="fmi2ExitInitializationMode") as err:
            fmu.exit_initialization()
    assert match in str(err.value)


def test_plant_bad_parameter_fails_initialisation(fmu_paths):
    with Fmu(fmu_paths["DeltaPlant"], "plant") as fmu:
        fmu.instantiate(0.0)
        fmu.set("m_l", -0.1)
        with pytest.raises(FmuError, match="m_l=-0.1"):
            fmu.exit_initialization()


@pytest.mark.parametrize("name,var", [("DeltaPlant", "tau[2]"), ("DeltaController", "theta[3]")])
def test_nan_input_fails_the_step_naming_variable_and_time(fmu_paths, name, var):
    fmu = _plant(fmu_paths[name], THETA0) if name == "DeltaPlant" else _controller(fmu_paths[name])
    with fmu:
        fmu.do_step(0.0, H)
        fmu.set(var, float("nan"))
        with pytest.raises(FmuError) as err:
            fmu.do_step(H, H)
    text = str(err.value)
    assert var in text and "t = 0.0005 s" in text and "not finite" in text


def test_plant_initial_pose_that_cannot_be_assembled_is_named(fmu_paths):
    with Fmu(fmu_paths["DeltaPlant"], "plant") as fmu:
        fmu.instantiate(0.0)
        # with Table 1 every pose closes (lb is long); with lb = 0.2 m the horizontal arms put
        # the sphere centres 0.275 m from the axis, beyond lb
        fmu.set("lb", 0.2)
        for i in (1, 2, 3):
            fmu.set(f"theta0[{i}]", 0.0)
        with pytest.raises(FmuError, match=r"theta = \(0, 0, 0\) rad do not close"):
            fmu.exit_initialization()
