"""Each FMU at its own step: sample and hold between its steps, refusals before the run, metrics at each
FMU's own rate, and the single-rate run unchanged to the last bit."""
import tomllib

import numpy as np
import pytest

from orchestrator.cli import main
from orchestrator.fmi.fmi2_cs import Fmi2CoSimulation as Fmu
from orchestrator.cosim.master import run
from orchestrator.outputs.metrics import compute_metrics
from orchestrator.system.scenario import DEFAULT_SCENARIO, ScenarioError, parse_scenario

H = 5e-4
V3 = lambda name: [f"{name}[{i}]" for i in (1, 2, 3)]  # noqa: E731


def _scenario(controller=None, plant=None, stop=1.0, master=H):
    data = tomllib.loads(DEFAULT_SCENARIO.read_text())
    data["master"].update(stop_time=stop, step_size=master)
    for name, step in (("controller", controller), ("plant", plant)):
        if step is not None:
            data["fmus"][name]["step_size"] = step
    return parse_scenario(data)


def _plain_gauss_seidel(fmu_paths, stop):
    """The single-rate algorithm written out on the FMI wrapper, independently of the master."""
    n = round(stop / H)
    with Fmu(fmu_paths["DeltaPlanner"], "planner") as planner, Fmu(fmu_paths["DeltaController"], "controller") \
            as controller, Fmu(fmu_paths["DeltaPlant"], "plant") as plant:
        for fmu in (planner, controller, plant):
            fmu.instantiate(0.0, stop)
        controller.set("sample_time", H)
        planner.exit_initialization()
        for i, name in enumerate(V3("theta_ref")):
            plant.set(f"theta0[{i + 1}]", planner.get(name))
        controller.exit_initialization()
        plant.exit_initialization()
        theta = []
        for k in range(n + 1):
            t = k * H
            ref, ff = (planner.get_reals(planner.refs(V3(x))) for x in ("theta_ref", "tau_ff"))
            th = plant.get_reals(plant.refs(V3("theta")))
            controller.set_reals(controller.refs(V3("theta_ref") + V3("tau_ff") + V3("theta")), ref + ff + th)
            tau = controller.get_reals(controller.refs(V3("tau")))
            plant.set_reals(plant.refs(V3("tau")), tau)
            theta.append(th)
            if k < n:
                for fmu in (planner, controller, plant):
                    fmu.do_step(t, H)
        return np.array(theta)


def test_single_rate_values_are_the_plain_algorithms_to_the_last_bit(fmu_paths):
    res = run(_scenario(stop=0.5), fmu_paths)
    assert np.array_equal(res.vector("plant.theta"), _plain_gauss_seidel(fmu_paths, 0.5))


def test_slow_fmus_are_sampled_and_held(fmu_paths):
    multi = run(_scenario(controller=2 * H, plant=2 * H), fmu_paths)
    single = run(_scenario(master=2 * H), fmu_paths)
    assert multi.fmu_steps_s == {"planner": H, "controller": 2 * H, "plant": 2 * H}
    for name, atol in (("plant.theta", 1e-12), ("plant.omega", 1e-12), ("controller.tau", 1e-9)):
        v = multi.vector(name)
        assert np.array_equal(v[1::2], v[0:-1:2]), name            # held over the odd master steps
        assert np.all(np.any(v[4::2] != v[3:-1:2], axis=1)), name   # and new at its own steps (once moving)
        # at its own points it is the single-rate run at 2h (the planner's time stamps differ by an ulp,
        # which the PID's derivative Kd/h turns into 1e-12 N*m)
        np.testing.assert_allclose(v[::2], single.vector(name), rtol=0, atol=atol, err_msg=name)
    ref = multi.vector("planner.theta_ref")
    assert np.all(np.any(ref[1::2] != ref[0:-1:2], axis=1))         # the planner keeps the fast rate
    fast, slow = compute_metrics(multi, _scenario().metrics), compute_metrics(single, _scenario().metrics)
    np.testing.assert_allclose(fast["peak_torque_rate_Nm_per_s"], slow["peak_torque_rate_Nm_per_s"], rtol=1e-9)
    np.testing.assert_allclose(fast["peak_tracking_error_rad"], slow["peak_tracking_error_rad"], rtol=1e-6)


def test_pid_at_half_the_plants_step_diverges_and_is_reported(tmp_path, fmu_paths, capsys):
    """The paper's PID at 0.5 ms on a plant that holds its torque for 1 ms: an independent model of the
    loop diverges within 0.75 s (docs/results.md, "Rates"). The run stops there, cleanly."""
    text = DEFAULT_SCENARIO.read_text().replace('fmu = "DeltaPlant"', 'fmu = "DeltaPlant"\nstep_size = 1e-3')
    (tmp_path / "s.toml").write_text(text.replace("stop_time = 10.0", "stop_time = 2.0"))
    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"), "--fmu-dir", fmu_dir]) == 1
    err = capsys.readouterr().err
    failed_at = float(err.split("at t = ")[1].split(" s")[0])
    assert "FMU 'plant'" in err and "fmi2DoStep" in err and 0.3 < failed_at < 0.75, err
    rows = (tmp_path / "o" / "results.csv").read_text().splitlines()
    assert float(rows[-1].split(",")[0]) == pytest.approx(failed_at, abs=1e-9)


@pytest.mark.parametrize("change,match", [
    (dict(plant=7e-4), r"its step 0.0007 s is not a whole multiple of the master step \[master\].step_size = 0.0005 s"),
    (dict(plant=1.5e-3, stop=1.0), r"the run of 1.0 s \(stop_time - start_time\) is not a whole number of its steps "
                                   r"of 0.0015 s"),
])
def test_steps_that_do_not_fit_are_refused_before_the_run(fmu_paths, change, match):
    with pytest.raises(ScenarioError, match=match):
        run(_scenario(**change), fmu_paths)
