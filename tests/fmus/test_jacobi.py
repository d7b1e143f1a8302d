"""The controller is right under any master: fed-through when its inputs are new, held otherwise,
so a Jacobi master (libcosim) gets one sample of delay and never a zero derivative."""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from components.analysis import analyse_pid
from components.closed_loop import simulate
from components.pid import PIDGains, PIDState, pid_step
from components.planner import PlannerSettings
from orchestrator.fmi.fmi2_cs import Fmi2CoSimulation as Fmu
from orchestrator.cosim.master import run
from orchestrator.system.load import load_scenario

H = 5e-4
V3 = lambda name: [f"{name}[{i}]" for i in (1, 2, 3)]  # noqa: E731


def test_tau_is_fed_through_when_inputs_are_new_and_held_otherwise(fmu_paths):
    gains, state = PIDGains(), PIDState()
    rng = np.random.default_rng(3)
    with Fmu(fmu_paths["DeltaController"], "pid") as fmu:
        fmu.instantiate(0.0)
        fmu.exit_initialization()
        ins, out = fmu.refs(V3("theta_ref") + V3("theta") + V3("tau_ff")), fmu.refs(V3("tau"))
        for k in range(20):
            ref, meas, ff = rng.normal(0, 0.1, 3), rng.normal(0, 0.1, 3), rng.normal(0, 0.3, 3)
            fmu.set_reals(ins, list(ref) + list(meas) + list(ff))
            want, state = pid_step(gains, state, ref - meas, ff)
            np.testing.assert_allclose(fmu.get_reals(out), want, rtol=1e-13)   # new inputs: fed through
            fmu.do_step(k * H, H)
            # read after the step without new inputs: the torque of the sample just taken, held
            np.testing.assert_allclose(fmu.get_reals(out), want, rtol=1e-13)
            np.testing.assert_allclose(fmu.get_reals(out), want, rtol=1e-13)   # a second read commits nothing
        # a step with no new inputs commits a sample of the held inputs: the derivative is then zero
        again, state = pid_step(gains, state, ref - meas, ff)
        fmu.do_step(20 * H, H)
        np.testing.assert_allclose(fmu.get_reals(out), again, rtol=1e-13)


def test_held_torque_and_inputs_set_flag_are_in_the_fmu_state(fmu_paths):
    with Fmu(fmu_paths["DeltaController"], "pid") as fmu:
        fmu.instantiate(0.0)
        fmu.exit_initialization()
        ins, out = fmu.refs(V3("theta_ref") + V3("theta") + V3("tau_ff")), fmu.refs(V3("tau"))
        fmu.set_reals(ins, [0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        fmu.do_step(0.0, H)
        held = fmu.get_reals(out)
        saved = fmu.get_state()                          # not fresh: tau is held
        fmu.set_reals(ins, [0.5, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        fresh = fmu.get_reals(out)
        assert fresh != held
        fmu.set_state(saved)
        assert fmu.get_reals(out) == held               # restored: held again, not the fresh value
        fmu.set_reals(ins, [0.5, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        saved_fresh = fmu.get_state()
        fmu.do_step(H, H)
        fmu.set_state(saved_fresh)
        assert fmu.get_reals(out) == fresh              # restored fresh: fed through again
        fmu.free_state(saved)
        fmu.free_state(saved_fresh)


def test_libcosim_runs_the_star_like_the_loop_with_one_sample_of_delay(fmu_paths):
    pytest.importorskip("libcosimpy")
    script = Path(__file__).with_name("libcosim_star.py")
    out = subprocess.run([sys.executable, str(script), str(fmu_paths["DeltaPlanner"]),
                          str(fmu_paths["DeltaController"]), str(fmu_paths["DeltaPlant"]), str(H), "10"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    theirs = json.loads([s for s in out.stdout.splitlines() if s.startswith("RESULT ")][-1][7:])
    peak = np.array(theirs["peak_tracking_error_rad"])
    settings = PlannerSettings()
    delayed = simulate(settings.robot, settings.plan(), PIDGains(), 10.0, delayed=True)
    np.testing.assert_allclose(peak, np.max(np.abs(delayed["theta_ref"] - delayed["theta"]), axis=0), rtol=1e-9)
    ours = run(load_scenario(), fmu_paths)           # our Gauss-Seidel master, 10 s
    gs = np.max(np.abs(ours.vector("planner.theta_ref") - ours.vector("plant.theta")), axis=0)
    np.testing.assert_allclose(peak, gs, rtol=0.05)


def test_one_sample_of_delay_takes_w_h_of_phase_at_the_same_crossover():
    settings = PlannerSettings()
    theta0 = settings.plan()(0.0).theta
    for loop in analyse_pid(settings.robot, PIDGains(), theta0):
        lost = math.degrees(loop.sampled_crossover_rad_s * H)
        assert loop.delayed_phase_margin_deg == pytest.approx(loop.sampled_phase_margin_deg - lost, abs=1e-6)
        assert 1.0 < loop.delayed_gain_margin < loop.sampled_gain_margin


def test_outputs_are_calculated_in_initialisation_mode(fmu_paths):
    """A master that reads before initialisation ends (libcosim iterates there) gets the plan's first point
    and the plant's initial pose, not start values of zero (FMI 2.0: initial = calculated)."""
    first = PlannerSettings(speed=0.05).plan()(0.0)
    with Fmu(fmu_paths["DeltaPlanner"], "planner") as planner, Fmu(fmu_paths["DeltaPlant"], "plant") as plant:
        planner.instantiate(0.0)
        planner.set("speed", 0.05)
        np.testing.assert_array_equal(planner.get_reals(planner.refs(V3("theta_ref"))), first.theta)
        assert planner.get("plan_duration") == pytest.approx(PlannerSettings(speed=0.05).plan().cartesian.t_end)
        plant.instantiate(0.0)
        for name, value in zip(V3("theta0"), first.theta):
            plant.set(name, float(value))
        np.testing.assert_array_equal(plant.get_reals(plant.refs(V3("theta"))), first.theta)
        np.testing.assert_allclose([plant.get(a) for a in "xyz"], first.position, atol=1e-12)
        planner.exit_initialization()
        plant.exit_initialization()
