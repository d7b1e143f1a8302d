"""The native C plant FMUs (FMI 2.0 ME + CS, FMI 3.0 CS), built into tmp_path and run by fmpy.

The reference is components.plant.ScalarModel: the C code transcribes it
operation by operation, so co-simulation results must agree to rounding.
"""
import ctypes
import math
import shutil
import sysconfig
from ctypes import byref

import numpy as np
import pytest
from fmpy import calloc, extract, free, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2LastSuccessfulTime)
from fmpy.fmi3 import FMU3Slave
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from components.cartesian import CartesianPlan, star_waypoints
from components.closed_loop import Reference, simulate
from components.dynamics import holding_torque
from components.joint_spline import JointPlan
from components.kinematics import inverse_kinematics
from components.parameters import PASSIVE_LINK_SPLITS, ParameterError, RobotParameters
from components.pid import PIDGains, PIDState, pid_step
from components.plant import ScalarModel, state_derivative
from fmus.native import build as native_build

H = 5e-4
P = RobotParameters()
MODEL = ScalarModel(P)
THETA0 = [float(v) for v in inverse_kinematics(P, [0.03, -0.02, -0.47])]
V3 = lambda name: [f"{name}[{i}]" for i in (1, 2, 3)]  # noqa: E731
OUTPUTS = V3("theta") + V3("omega") + ["x", "y", "z"]
VERSIONS = ["DeltaPlantNative", "DeltaPlantNative3"]
#: SI base-unit exponents, written out independently of fmus/native/model_description.py
SI = {"rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "rad/s^2": {"rad": 1, "s": -2}, "m": {"m": 1},
      "m/s^2": {"m": 1, "s": -2}, "kg": {"kg": 1}, "kg*m^2": {"kg": 1, "m": 2}, "N*m": {"kg": 1, "m": 2, "s": -2},
      "N*m*s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1}, "s": {"s": 1}}


@pytest.fixture(scope="module")
def native(tmp_path_factory):
    paths = native_build.build_native_fmus(tmp_path_factory.mktemp("native"))
    if not paths:
        pytest.skip(native_build.unavailable_reason())
    return paths


class Native:
    """One instance of a native FMU through fmpy's classes: variables by name, log messages kept."""

    def __init__(self, path, interface="CoSimulation", name="plant"):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.log = []
        kind = self.md.modelExchange if interface == "ModelExchange" else self.md.coSimulation
        kw = dict(guid=self.md.guid, unzipDirectory=self.dir, modelIdentifier=kind.modelIdentifier, instanceName=name)
        if self.fmi3:
            self.fmu = FMU3Slave(**kw)
            self.fmu.instantiate(logMessage=lambda env, status, cat, msg: self.log.append((status, msg.decode())))
        else:
            self.fmu = (FMU2Model if interface == "ModelExchange" else FMU2Slave)(**kw)
            cb = fmi2CallbackFunctions()
            cb.logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: self.log.append((status,
                                                                                                    msg.decode())))
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            addLoggerProxy(byref(cb))
            self._callbacks = cb
            self.fmu.instantiate(callbacks=cb)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        try:
            self.fmu.terminate()
        except FMICallException:
            pass
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)

    def refs(self, names):
        return [self.vars[n].valueReference for n in names]

    def get(self, names):
        return (self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)(self.refs(names))

    def set(self, names, values):
        (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)(self.refs(names), [float(v) for v in values])

    def get_string(self, names):
        values = self.fmu.getString(self.refs(names))
        return [v.decode() if isinstance(v, bytes) else v for v in values]   # fmpy: bytes (FMI 2), str (FMI 3)

    def set_start(self, name, value):
        if self.vars[name].type == "String":
            self.fmu.setString(self.refs([name]), [value])
        elif self.vars[name].type in ("Integer", "Int32"):
            (self.fmu.setInt32 if self.fmi3 else self.fmu.setInteger)(self.refs([name]), [int(value)])
        else:
            self.set([name], [value])

    def initialise(self, t0=0.0, **start):
        """Set start values (name -> value; theta0=... and omega0=... set all three), then initialise."""
        for name, value in start.items():
            if name in ("theta0", "omega0"):
                self.set(V3(name), value)
            else:
                self.set_start(name, value)
        if self.fmi3:
            self.fmu.enterInitializationMode(startTime=t0)
        else:
            self.fmu.setupExperiment(startTime=t0)
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        return self

    def step(self, t, h):
        self.fmu.doStep(t, h)

    def time(self):
        if self.fmi3:
            return self.get(["time"])[0]
        return self.fmu.getRealStatus(fmi2LastSuccessfulTime)

    def messages(self):
        return "\n".join(m for _, m in self.log)


def _python_run(theta, omega, taus, h, substeps=1, model=MODEL):
    out = []
    for tau in taus:
        theta, omega = model.rk4_step(theta, omega, tau, h, substeps)
        out.append(theta + omega + list(model.position(theta)))
    return np.array(out)


# --- model description -------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", VERSIONS)
def test_validation_is_clean(native, name):
    assert validate_fmu(str(native[name])) == []


@pytest.mark.parametrize("name", VERSIONS)
def test_variables_are_those_of_the_pythonfmu_plant_with_si_units(native, fmu_paths, name):
    ours = read_model_description(str(fmu_paths["DeltaPlant"]))
    md = read_model_description(str(native[name]))
    mine = {v.name: v for v in md.modelVariables}
    extra = set(mine) - {v.name for v in ours.modelVariables}
    assert extra == ({"time"} if name.endswith("3") else {f"der({s})" for s in V3("theta") + V3("omega")})
    # names, causality, variability, descriptions, types and starts; not value references (masters use names)
    types = {"Real": ("Real", "Float64"), "Integer": ("Integer", "Int32"), "String": ("String",)}
    for v in ours.modelVariables:
        n = mine[v.name]
        assert (n.causality, n.variability, n.description) == (v.causality, v.variability, v.description), v.name
        assert n.type in types[v.type], v.name
        assert (n.start is None) == (v.start is None), v.name
        if v.type == "String":
            assert n.start == v.start, v.name
        elif v.start is not None:
            assert float(n.start) == float(v.start), v.name
    assert mine["passive_link_split"].start == RobotParameters().passive_link_split == "paper"
    units = {u.name: u.baseUnit for u in md.unitDefinitions}
    for v in md.modelVariables:
        if v.type in ("Real", "Float64"):
            assert v.unit == v.description.rsplit(", ", 1)[-1], v.name
            base = units[v.unit]
            assert base.factor == 1.0 and base.offset == 0.0
            exps = {k: getattr(base, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad") if getattr(base, k)}
            assert exps == SI[v.unit], v.name
    # no direct feedthrough: outputs depend on no input
    for u in md.outputs:
        assert not any(d.causality == "input" for d in (u.dependencies or [])), u.variable.name
        if name.endswith("3"):
            assert u.dependencies == []


def test_model_exchange_declares_six_states_and_no_events(native):
    md = read_model_description(str(native["DeltaPlantNative"]))
    assert md.numberOfEventIndicators == 0
    assert [d.variable.derivative.name for d in md.derivatives] == V3("theta") + V3("omega")
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "DeltaPlantNative"
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert md.coSimulation.canGetAndSetFMUstate and md.modelExchange.canGetAndSetFMUstate


# --- co-simulation equals components ------------------------------------------------------------------------------

@pytest.fixture(scope="module", params=PASSIVE_LINK_SPLITS)
def star_loop(request):
    """2 s of the star at 0.5 ms closed by the paper's PID, for one passive-link split:
    (params, reference, gains, closed_loop.simulate run)."""
    params = RobotParameters(passive_link_split=request.param)
    plan = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
    reference = Reference(params, plan, JointPlan.from_cartesian(params, plan, 10), "combined", "hold")
    gains = PIDGains(sample_time=H)
    return params, reference, gains, simulate(params, reference, gains, 2.0)


@pytest.mark.parametrize("name", VERSIONS)
def test_closed_loop_with_the_fmu_equals_components_simulate(native, star_loop, name):
    """The C model repeats ScalarModel's floating-point operations in order: the runs are bit-identical."""
    params, reference, gains, want = star_loop
    model = ScalarModel(params)
    n = len(want["time"]) - 1
    theta, state = list(reference(0.0).theta), PIDState()
    got = {k: np.empty((n + 1, 3)) for k in ("theta", "omega", "tau")}
    with Native(native[name]).initialise(theta0=theta, passive_link_split=params.passive_link_split) as fmu:
        assert fmu.get_string(["passive_link_split"]) == [params.passive_link_split]
        omega = fmu.get(V3("omega"))
        for k in range(n + 1):
            ref = reference(k * H)
            tau, next_state = pid_step(gains, state, [ref.theta[j] - theta[j] for j in range(3)], ref.tau_ff)
            got["theta"][k], got["omega"][k], got["tau"][k] = theta, omega, tau
            if k < n:
                state = next_state
                fmu.set(V3("tau"), tau)
                fmu.step(k * H, H)
                out = fmu.get(OUTPUTS)
                theta, omega = out[:3], out[3:6]
        assert fmu.time() == pytest.approx(n * H, abs=1e-12)
        assert out[6:] == list(model.position(theta))
    diff = {k: float(np.max(np.abs(got[k] - want[k]))) for k in got}
    print(f"{name} ({params.passive_link_split}): max |FMU - ScalarModel| over {n} steps: {diff}")
    assert diff == {"theta": 0.0, "omega": 0.0, "tau": 0.0}
    assert np.ptp(want["theta"], axis=0).min() > 0.05   # the robot did draw the star


@pytest.mark.parametrize("name", VERSIONS)
def test_variable_steps_substeps_and_parameters_equal_components(native, name):
    params = dict(payload=0.3, g=9.6, la=0.2, m_l=0.15)
    model = ScalarModel(RobotParameters(**params))
    theta0 = [float(v) for v in inverse_kinematics(model.params, [0.02, 0.01, -0.46])]
    rng = np.random.default_rng(3)
    hs = rng.uniform(2e-4, 2e-3, 300)
    taus = np.asarray(holding_torque(model.params, np.array(theta0))) + rng.normal(0, 0.05, (300, 3))
    theta, omega, want, t = theta0, [0.1, -0.2, 0.05], [], 0.0
    got, times = [], []
    with Native(native[name]).initialise(theta0=theta0, omega0=[0.1, -0.2, 0.05], substeps=3, **params) as fmu:
        for h, tau in zip(hs, taus):
            fmu.set(V3("tau"), tau)
            fmu.step(t, h)
            t = t + h
            got.append(fmu.get(OUTPUTS))
            times.append(fmu.time())
            theta, omega = model.rk4_step(theta, omega, tau, h, 3)
            want.append(theta + omega + list(model.position(theta)))
    print(f"{name}: max |FMU - ScalarModel| with variable steps: {np.max(np.abs(np.array(got) - want)):.3g}")
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert times[-1] == t
    assert np.max(np.abs(np.array(want)[:, :3] - theta0)) > 1e-3   # it moved


# --- model exchange -----------------------------------------------------------------------------------------------

def test_model_exchange_fall_equals_solve_ivp(native):
    res = simulate_fmu(str(native["DeltaPlantNative"]), fmi_type="ModelExchange", solver="CVode",
                       relative_tolerance=1e-10, stop_time=0.25, output_interval=0.005,
                       start_values={f"theta0[{i + 1}]": v for i, v in enumerate(THETA0)},
                       output=V3("theta") + V3("omega") + ["x", "y", "z"])
    sol = solve_ivp(lambda t, y: state_derivative(P, y, np.zeros(3)), (0.0, 0.25), THETA0 + [0.0] * 3,
                    method="DOP853", rtol=1e-12, atol=1e-12, t_eval=res["time"])
    theta = np.stack([res[n] for n in V3("theta")], axis=1)
    err = float(np.max(np.abs(theta - sol.y[:3].T)))
    print(f"ME (CVode rtol 1e-10) vs DOP853: max theta error {err:.3g} rad over {len(res)} samples")
    assert err < 1e-6
    assert np.max(np.abs(theta[-1] - THETA0)) > 0.3   # a real fall
    for k in range(0, len(res), 5):   # outputs are FK of the states
        np.testing.assert_allclose([res["x"][k], res["y"][k], res["z"][k]], MODEL.position(list(theta[k])),
                                   atol=1e-12)


@pytest.mark.parametrize("split", PASSIVE_LINK_SPLITS)
def test_model_exchange_derivatives_equal_scalar_model(native, split):
    rng = np.random.default_rng(5)
    model = ScalarModel(RobotParameters(passive_link_split=split))
    with Native(native["DeltaPlantNative"], "ModelExchange") as me:
        me.initialise(theta0=THETA0, passive_link_split=split)
        fmu = me.fmu
        info = fmu.newDiscreteStates()
        assert not any(info[:5])   # no new discrete states, no termination, no time event
        x, dx, nominal = (ctypes.c_double * 6)(), (ctypes.c_double * 6)(), (ctypes.c_double * 6)()
        with pytest.raises(FMICallException):   # states are set in Continuous-Time Mode only
            fmu.setContinuousStates(x, 6)
        assert "fmi2SetContinuousStates must not be called in Event Mode" in me.messages()
        fmu.enterContinuousTimeMode()
        fmu.getContinuousStates(x, 6)
        assert list(x) == THETA0 + [0.0] * 3
        fmu.getNominalsOfContinuousStates(nominal, 6)
        assert list(nominal) == [1.0] * 6
        fmu.getEventIndicators((ctypes.c_double * 0)(), 0)
        checked, worst = 0, 0.0
        for k in range(60):
            theta = list(np.array(THETA0) + rng.uniform(-0.4, 0.4, 3))
            omega, tau = list(rng.uniform(-3, 3, 3)), list(rng.uniform(-2, 2, 3))
            try:
                p = model.position(theta)
            except ValueError:
                continue
            want = omega + model.acceleration(theta, omega, tau)
            fmu.setTime(0.01 * k)
            me.set(V3("tau"), tau)
            fmu.setContinuousStates((ctypes.c_double * 6)(*theta, *omega), 6)
            fmu.getDerivatives(dx, 6)
            worst = max(worst, float(np.max(np.abs(np.array(list(dx)) - want))))
            assert me.get([f"der({s})" for s in V3("theta") + V3("omega")]) == list(dx)
            np.testing.assert_allclose(me.get(["x", "y", "z"]), p, atol=1e-15)
            assert fmu.completedIntegratorStep() == (False, False)
            checked += 1
        print(f"ME derivatives ({split}) vs ScalarModel.acceleration at {checked} states: max diff {worst:.3g}")
        assert checked > 40 and worst == 0.0
        # a state that cannot be assembled: discard, with the angles named
        fmu.setContinuousStates((ctypes.c_double * 6)(2.5, -1.0, 1.9, 0.0, 0.0, 0.0), 6)
        with pytest.raises(FMICallException) as err:
            fmu.getDerivatives(dx, 6)
        assert err.value.status == 2
        assert "theta = (2.5, -1, 1.9) rad do not close the kinematic chains" in me.messages()


# --- FMU state ----------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", VERSIONS)
def test_fmu_state_round_trip_replays_and_carries_parameters_and_time(native, name):
    rng = np.random.default_rng(11)
    params = RobotParameters(payload=0.4, passive_link_split="uniform_rod")
    start = dict(theta0=THETA0, payload=0.4, substeps=2, passive_link_split="uniform_rod")
    taus = np.asarray(holding_torque(params, np.array(THETA0))) + rng.normal(0, 0.1, (300, 3))

    def run(fmu, k0, k1):
        out = []
        for k in range(k0, k1):
            fmu.set(V3("tau"), taus[k])
            fmu.step(k * H, H)
            out.append(fmu.get(OUTPUTS))
        return out

    with Native(native[name], name="a").initialise(**start) as a, Native(native[name], name="b").initialise() as b:
        at_100 = run(a, 0, 100)[-1]
        state = a.fmu.getFMUState()
        blob = a.fmu.serializeFMUState(state)
        first = run(a, 100, 300)
        a.fmu.setFMUState(state)
        assert a.time() == pytest.approx(100 * H, abs=1e-15)
        assert a.get(V3("tau")) == list(taus[99])
        second = run(a, 100, 300)
        # into another instance with default parameters: the state brings payload, substeps, split and time along
        assert b.get_string(["passive_link_split"]) == ["paper"]
        restored = b.fmu.deserializeFMUState(blob)
        b.fmu.setFMUState(restored)
        b.fmu.freeFMUState(restored)
        assert b.get(["payload"]) == [0.4] and b.time() == pytest.approx(100 * H, abs=1e-15)
        assert b.get_string(["passive_link_split"]) == ["uniform_rod"]
        get_int = b.fmu.getInt32 if b.fmi3 else b.fmu.getInteger
        assert get_int(b.refs(["substeps"])) == [2]
        third = run(b, 100, 300)
        a.fmu.freeFMUState(state)
    assert first == second == third
    assert first[0] != first[-1]
    # and it is the uniform-rod model that ran on (substeps 2, payload 0.4)
    want = _python_run(at_100[:3], at_100[3:6], taus[100:300], H, 2, ScalarModel(params))
    assert first == [list(row) for row in want]


# --- errors -------------------------------------------------------------------------------------------------------

def _python_error(**kw):
    with pytest.raises(ParameterError) as err:
        RobotParameters(**kw)
    return str(err.value)


@pytest.mark.parametrize("name", VERSIONS)
@pytest.mark.parametrize("start,expected", [
    ({"la": -0.25}, _python_error(la=-0.25)),
    ({"g": -9.81}, _python_error(g=-9.81)),
    ({"m_p": math.nan}, _python_error(m_p=math.nan)),
    ({"R": 1.0, "r": 0.1, "la": 0.3}, _python_error(R=1.0, r=0.1, la=0.3)),
    ({"substeps": 0}, "substeps=0 must be an integer >= 1"),
    ({"omega0[2]": math.inf}, "initial state must be finite: omega0[2] = inf"),
    ({"passive_link_split": "xyz"}, _python_error(passive_link_split="xyz")),
    ({"passive_link_split": "Paper"}, _python_error(passive_link_split="Paper")),
    ({"passive_link_split": ""}, _python_error(passive_link_split="")),
    ({"passive_link_split": "rod's\tend\\"}, _python_error(passive_link_split="rod's\tend\\")),  # repr quoting
    ({"passive_link_split": "xyz", "la": -0.25}, _python_error(passive_link_split="xyz", la=-0.25)),  # split first
])
def test_bad_parameter_is_an_error_naming_it(native, name, start, expected):
    with Native(native[name]) as fmu:
        with pytest.raises(FMICallException) as err:
            fmu.initialise(**start)
        assert err.value.status == 3   # fmi2Error / fmi3Error
        assert f"{name} 'plant' could not initialise at t = 0 s: {expected}" in fmu.messages()


@pytest.mark.parametrize("name", VERSIONS)
def test_initial_pose_that_cannot_be_assembled_is_named(native, name):
    theta0 = [2.5, -1.0, 1.9]
    with pytest.raises(ValueError) as python:
        MODEL.position(theta0)
    with Native(native[name]) as fmu:
        with pytest.raises(FMICallException):
            fmu.initialise(theta0=theta0)
        assert f"could not initialise at t = 0 s: {python.value}" in fmu.messages()


@pytest.mark.parametrize("name", VERSIONS)
def test_nan_torque_discards_the_step_naming_input_and_time(native, name):
    hold = list(holding_torque(P, np.array(THETA0)))
    with Native(native[name]).initialise(theta0=THETA0) as fmu:
        for k in range(5):
            fmu.set(V3("tau"), hold)
            fmu.step(k * H, H)
        before = fmu.get(OUTPUTS)
        fmu.set(V3("tau"), [hold[0], math.nan, hold[2]])
        with pytest.raises(FMICallException) as err:
            fmu.step(5 * H, H)
        assert err.value.status == 2   # discard
        assert f"{name} 'plant': input tau[2] = nan at t = 0.0025 s is not finite" in fmu.messages()
        assert fmu.get(OUTPUTS) == before and fmu.time() == pytest.approx(5 * H, abs=1e-15)
        fmu.set(V3("tau"), [hold[0] + 0.1, hold[1], hold[2]])   # the master may go on with a finite torque
        fmu.step(5 * H, H)
        want = _python_run(before[:3], before[3:6], [[hold[0] + 0.1, hold[1], hold[2]]], H)
        assert fmu.get(OUTPUTS) == list(want[-1])


@pytest.mark.parametrize("name", VERSIONS)
def test_leaving_the_workspace_discards_the_step_with_a_message(native, name):
    theta0, omega0 = [0.17135] * 3, [200.0, -200.0, 0.0]   # one 10 ms step of a violent swing
    theta, omega = MODEL.rk4_step(theta0, omega0, [0.0] * 3, 0.01)
    with pytest.raises(ValueError) as python:
        MODEL.position(theta)
    with Native(native[name]).initialise(theta0=theta0, omega0=omega0) as fmu:
        with pytest.raises(FMICallException) as err:
            fmu.step(0.0, 0.01)
        assert err.value.status == 2
        assert (f"integration failed on [0, 0.01] s: {python.value} (the robot left its workspace)"
                in fmu.messages())
        assert fmu.get(V3("theta")) == theta0 and fmu.time() == 0.0


@pytest.mark.parametrize("name", VERSIONS)
def test_fixed_parameters_and_outputs_cannot_be_set_while_running(native, name):
    with Native(native[name]).initialise(passive_link_split="uniform_rod") as fmu:
        for var in ("la", "theta[1]"):
            with pytest.raises(FMICallException) as err:
                fmu.set([var], [0.3])
            assert err.value.status == 3
        with pytest.raises(FMICallException) as err:
            fmu.set_start("passive_link_split", "paper")
        assert err.value.status == 3
        assert "la is a fixed parameter" in fmu.messages()
        assert "passive_link_split is a fixed parameter" in fmu.messages()
        assert "theta[1] is not an input or a parameter" in fmu.messages()
        assert fmu.get(["la"]) == [P.la]
        assert fmu.get_string(["passive_link_split"]) == ["uniform_rod"]
        fmu.fmu.reset()   # back to the start values
        assert fmu.get_string(["passive_link_split"]) == ["paper"]


@pytest.mark.parametrize("name", VERSIONS)
def test_split_longer_than_kept_is_refused_when_set(native, name):
    with Native(native[name]) as fmu:
        with pytest.raises(FMICallException) as err:
            fmu.set_start("passive_link_split", "u" * 256)
        assert err.value.status == 3
        assert "a value of 256 bytes for passive_link_split is too long (at most 255 bytes)" in fmu.messages()
        assert fmu.get_string(["passive_link_split"]) == ["paper"]
        fmu.set_start("passive_link_split", "u" * 255)   # kept whole, then named at initialisation
        assert fmu.get_string(["passive_link_split"]) == ["u" * 255]
        with pytest.raises(FMICallException):
            fmu.initialise()
        assert _python_error(passive_link_split="u" * 255) in fmu.messages()


# --- the build ----------------------------------------------------------------------------------------------------

def test_source_files_cover_every_c_file_and_module_and_exist():
    listed = set(native_build.source_files())
    assert all(p.exists() for p in listed)
    assert set(native_build.NATIVE.glob("*.[ch]")) <= listed
    assert set(native_build.NATIVE.glob("*.py")) - {native_build.NATIVE / "__init__.py"} <= listed


def test_without_a_compiler_nothing_is_built(tmp_path, monkeypatch):
    cc = sysconfig.get_config_var("CC") or ""
    if "/" in cc.split(" ")[0]:
        pytest.skip(f"sysconfig CC is an absolute path ({cc})")
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    assert native_build.build_native_fmus(tmp_path / "out") == {}
    assert "no C compiler" in native_build.unavailable_reason()
    assert not (tmp_path / "out").exists()
