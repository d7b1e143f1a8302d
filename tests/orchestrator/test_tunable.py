"""Tunable parameters set while a run goes (the master's steering hook, what ``serve``'s gain fields use): our
controller's gains (FMI 2.0 co-simulation, pythonfmu), and the Reference FMUs' tunable coefficient of restitution in
FMI 2.0 and 3.0, co-simulation (set at a communication point) and Model Exchange (set in event mode)."""
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy import extract

from orchestrator.cosim.master import run
from orchestrator.system.load import load_scenario
from orchestrator.system.one_fmu import INSTANCE, fmu_scenario
from orchestrator.system.scenario import DEFAULT_SCENARIO
from tests.conformance.reference_cases import reference_root


class Steer:
    """Asks for ``changes`` at point ``at`` and notes what the master did with them."""

    def __init__(self, at: int, changes):
        self.at, self.changes, self.applied_, self.refused_ = at, list(changes), [], []

    def __call__(self, k, t):
        """The changes once, at point ``at`` (the master asks again at the same point until nothing comes)."""
        if k == self.at and self.changes:
            changes, self.changes = self.changes, []
            return changes
        return None

    def applied(self, t, name, old, new):
        self.applied_.append((t, name, old, new))

    def refused(self, t, name, reason):
        self.refused_.append((t, name, reason))


def _column(results, name):
    return results.data[:, results.names.index(name)]


def test_our_controller_declares_its_gains_tunable_and_nothing_else(fmu_paths):
    md = read_model_description(str(fmu_paths["DeltaController"]))
    tunable = sorted(v.name for v in md.modelVariables if v.variability == "tunable")
    assert tunable == sorted(f"{g}[{j}]" for g in ("Kp", "Ki", "Kd") for j in (1, 2, 3))


def test_a_gain_set_at_the_first_point_runs_exactly_as_the_same_gain_given_before_the_run(fmu_paths):
    star = load_scenario(DEFAULT_SCENARIO, 0.5)
    steer = Steer(0, [("controller", "Kp[2]", 140.0), ("controller", "Kd[3]", 20.0)])
    steered = run(star, fmu_paths, steer=steer)
    given = run(star.with_parameters("controller", **{"Kp[2]": 140.0, "Kd[3]": 20.0}), fmu_paths)
    assert np.array_equal(steered.data, given.data)
    assert [(name, new) for _, name, _, new in steer.applied_] == [("controller.Kp[2]", 140.0),
                                                                   ("controller.Kd[3]", 20.0)]


def test_a_gain_changed_mid_run_changes_the_torque_from_that_point_by_the_new_gain_times_the_error(fmu_paths):
    """Gauss-Seidel: at point k the controller reads theta_ref and theta, which are those of the run without the
    change (it started at k), so tau[1] differs by exactly (Kp_new - Kp_old) * e[1] at k."""
    star = load_scenario(DEFAULT_SCENARIO, 0.5)
    k = 400                                      # t = 0.2 s
    steer = Steer(k, [("controller", "Kp[1]", 300.0)])
    plain, steered = run(star, fmu_paths), run(star, fmu_paths, steer=steer)
    assert np.array_equal(plain.data[:k], steered.data[:k])
    (t, name, old, new), = steer.applied_
    assert (t, name, new) == (pytest.approx(0.2, abs=1e-12), "controller.Kp[1]", 300.0)
    error = _column(plain, "planner.theta_ref[1]")[k] - _column(plain, "plant.theta[1]")[k]
    assert error != 0.0
    jump = _column(steered, "controller.tau[1]")[k] - _column(plain, "controller.tau[1]")[k]
    assert jump == pytest.approx((300.0 - old) * error, rel=1e-9)
    assert np.array_equal(_column(steered, "controller.tau[2]")[k], _column(plain, "controller.tau[2]")[k])


def test_a_fixed_parameter_or_a_missing_instance_is_refused_and_the_run_goes_on_unchanged(fmu_paths):
    star = load_scenario(DEFAULT_SCENARIO, 0.1)
    steer = Steer(10, [("controller", "sample_time", 1e-3), ("nobody", "Kp[1]", 1.0)])
    steered, plain = run(star, fmu_paths, steer=steer), run(star, fmu_paths)
    assert np.array_equal(steered.data, plain.data) and not steer.applied_
    (_, first, why), (_, second, why2) = steer.refused_
    assert first == "controller.sample_time" and "fixed parameter" in why
    assert second == "nobody.Kp[1]" and "nobody" in why2


def test_the_controllers_saved_state_holds_the_gains_set_while_it_ran(fmu_paths, tmp_path):
    path = fmu_paths["DeltaController"]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), str(tmp_path / "x")),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="c")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    refs = [vr["theta_ref[1]"], vr["theta[1]"]]
    fmu.setReal(refs, [0.01, 0.0])
    fmu.setReal([vr["Kp[1]"]], [200.0])
    state = fmu.getFMUstate()
    tau_200 = fmu.getReal([vr["tau[1]"]])[0]
    fmu.setReal([vr["Kp[1]"]], [10.0])
    tau_10 = fmu.getReal([vr["tau[1]"]])[0]
    fmu.setFMUstate(state)
    assert fmu.getReal([vr["Kp[1]"]]) == [200.0]
    fmu.setReal(refs, [0.01, 0.0])
    assert fmu.getReal([vr["tau[1]"]])[0] == tau_200 != tau_10
    assert tau_200 - tau_10 == pytest.approx(190.0 * 0.01, rel=1e-12)
    fmu.freeFMUstate(state)
    fmu.terminate()
    fmu.freeInstance()


CASES = [(fmi, interface) for fmi in ("fmi2", "fmi3") for interface in ("co_simulation", "model_exchange")]


@pytest.mark.parametrize("fmi, interface", CASES)
def test_a_reference_fmus_tunable_parameter_set_while_it_runs(fmi, interface):
    """BouncingBall's ``e`` (tunable): set at the first point it runs as when given before the run; set at a
    later point, every row before it is unchanged and the next bounce is lower."""
    root = reference_root()
    if root is None:
        pytest.skip("set REFERENCE_FMUS to the Reference FMUs' folder (.ci/run does)")
    scenario = fmu_scenario(root / fmi / "BouncingBall.fmu", interface, stop_time=3.0, step_size=0.01)
    steered = run(scenario, {}, steer=Steer(0, [(INSTANCE, "e", 0.5)]))
    given = run(scenario.with_parameters(INSTANCE, e=0.5), {})
    assert np.allclose(steered.data, given.data, rtol=1e-12, atol=1e-12)
    plain = run(scenario, {})
    k = 20                                       # t = 0.2 s, falling from 1 m: the first bounce is at 0.45 s
    later = run(scenario, {}, steer=Steer(k, [(INSTANCE, "e", 0.5)]))
    assert np.array_equal(later.data[:k], plain.data[:k])
    h, lower = _column(plain, f"{INSTANCE}.h"), _column(later, f"{INSTANCE}.h")
    after = slice(60, 150)                       # the flight after the first bounce: its apex is e^2 of 1 m
    assert h[after].max() == pytest.approx(0.7 ** 2, abs=0.02)
    assert lower[after].max() == pytest.approx(0.5 ** 2, abs=0.02)
