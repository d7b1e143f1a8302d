"""The master and the delta-cosim command line, end to end on real FMUs."""
import json

import numpy as np
import pytest

from fmu_edit import copy_fmu

from components.cartesian import CartesianPlan, star_waypoints
from components.closed_loop import Reference, simulate
from components.joint_spline import JointPlan
from components.parameters import RobotParameters
from components.pid import PIDGains
from orchestrator.cli import main
from orchestrator.cosim.master import ContractError, CosimError, run
from orchestrator.system.load import load_scenario
from orchestrator.system.scenario import DEFAULT_SCENARIO, ScenarioError


@pytest.fixture(scope="module")
def fmu_dir(fmu_paths):
    return str(next(iter(fmu_paths.values())).parent)


@pytest.mark.parametrize("mode", ["combined", "cartesian"])
def test_cosim_equals_in_process_simulation(fmu_paths, mode):
    scenario = load_scenario().with_parameters("planner", mode=mode).with_times(stop_time=0.5)
    res = run(scenario, fmu_paths)
    P = RobotParameters()
    plan = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
    ref = Reference(P, plan, JointPlan.from_cartesian(P, plan, 10), mode, "hold")
    out = simulate(P, ref, PIDGains(), 0.5)
    np.testing.assert_allclose(res.vector("plant.theta"), out["theta"], atol=1e-9)
    np.testing.assert_allclose(res.vector("controller.tau"), out["tau"], atol=1e-9)
    assert len(res.time) == 1001 and res.time[-1] == pytest.approx(0.5)


def test_cli_run_default_scenario_writes_results_metrics_plots(tmp_path, fmu_dir, capsys):
    assert main(["run", "--stop-time", "0.5", "--out", str(tmp_path), "--fmu-dir", fmu_dir]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    for key in ("peak_tracking_error_rad", "rms_tracking_error_rad", "peak_torque_Nm", "rms_torque_Nm",
                "peak_torque_rate_Nm_per_s", "peak_ref_jerk_rad_per_s3"):
        assert len(metrics[key]) == 3
    assert metrics["mode"] == "combined" and metrics["steps"] == 1000 and metrics["step_size_s"] == 5e-4
    assert 0 < metrics["peak_path_deviation_m"] < 2e-3
    header = (tmp_path / "results.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time" and "plant.theta[1]" in header and "planner.x_ref" in header
    for png in ("path.png", "tracking.png", "torque.png", "tracking_error.png", "reference_jerk.png"):
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG"
    assert "peak tracking error" in capsys.readouterr().out


def test_cli_run_toml_scenario_with_own_waypoints(tmp_path, fmu_dir):
    text = DEFAULT_SCENARIO.read_text().replace('waypoints = ""', 'waypoints = "0,0,-0.45;0.05,0,-0.45;0.05,0.05,-0.5"')
    text = text.replace("stop_time = 10.0", "stop_time = 0.25")
    scenario = tmp_path / "square.toml"
    scenario.write_text(text)
    assert main(["run", str(scenario), "--out", str(tmp_path / "o"), "--fmu-dir", fmu_dir]) == 0
    data = np.genfromtxt(tmp_path / "o" / "results.csv", delimiter=",", names=True)
    assert data["time"][-1] == pytest.approx(0.25)
    assert data["plannerx_ref"][-1] > 0.0  # moving towards +x


def test_compare_combined_lowers_peak_torque_rate(tmp_path, fmu_dir):
    assert main(["compare", "--stop-time", "2.5", "--out", str(tmp_path), "--fmu-dir", fmu_dir]) == 0
    doc = json.loads((tmp_path / "comparison.json").read_text())
    assert set(doc) == {"cartesian", "combined", "reduction_percent", "paper"}
    rate_c, rate_j = doc["cartesian"]["peak_torque_rate_Nm_per_s"], doc["combined"]["peak_torque_rate_Nm_per_s"]
    assert all(j < c for j, c in zip(rate_j, rate_c))
    assert "| peak torque [N*m] | 2 |" in (tmp_path / "comparison.md").read_text()
    assert (tmp_path / "cartesian" / "results.csv").exists() and (tmp_path / "combined" / "metrics.json").exists()


def test_plant_swap_gives_same_results(tmp_path, fmu_paths, fmu_dir):
    other = copy_fmu(fmu_paths["DeltaPlant"], tmp_path / "VendorPlant.fmu")
    assert main(["run", "--stop-time", "0.2", "--out", str(tmp_path / "a"), "--fmu-dir", fmu_dir]) == 0
    assert main(["run", "--stop-time", "0.2", "--plant", str(other), "--out", str(tmp_path / "b"),
                 "--fmu-dir", fmu_dir]) == 0
    assert (tmp_path / "a" / "results.csv").read_text() == (tmp_path / "b" / "results.csv").read_text()
    # and --plant really is the plant that runs: a broken one given the same way is refused
    broken = copy_fmu(fmu_paths["DeltaPlant"], tmp_path / "Broken.fmu", drop="tau[3]")
    assert main(["run", "--stop-time", "0.2", "--plant", str(broken), "--out", str(tmp_path / "c"),
                 "--fmu-dir", fmu_dir]) == 2


def test_plant_lacking_tau3_is_refused(tmp_path, fmu_paths):
    broken = copy_fmu(fmu_paths["DeltaPlant"], tmp_path / "Broken.fmu", drop="tau[3]")
    with pytest.raises(ContractError, match=r"missing input tau\[3\]"):
        run(load_scenario().with_fmu("plant", str(broken)).with_times(stop_time=0.01), fmu_paths)


def test_fixed_step_plant_is_refused_at_another_step(tmp_path, fmu_paths):
    def fixed_step(root):
        root.find("CoSimulation").set("canHandleVariableCommunicationStepSize", "false")
        root.insert(2, ET.Element("DefaultExperiment", {"stepSize": "0.001"}))

    import xml.etree.ElementTree as ET
    plant = copy_fmu(fmu_paths["DeltaPlant"], tmp_path / "FixedStep.fmu", edit=fixed_step)
    text = DEFAULT_SCENARIO.read_text().replace('fmu = "DeltaPlant"', f'fmu = "{plant}"\nstep_size = 5e-4')
    (tmp_path / "s.toml").write_text(text)
    with pytest.raises(ScenarioError, match=r"declares stepSize = 0.001 s, but \[fmus.plant\].step_size is 0.0005 s"):
        run(load_scenario(tmp_path / "s.toml").with_times(stop_time=0.01), fmu_paths)


def test_once_per_process_fmu_is_not_instantiated_twice(tmp_path, fmu_paths):
    def once(root):
        root.find("CoSimulation").set("canBeInstantiatedOnlyOncePerProcess", "true")

    plant = copy_fmu(fmu_paths["DeltaPlant"], tmp_path / "Once.fmu", edit=once)
    text = DEFAULT_SCENARIO.read_text().replace('fmu = "DeltaPlant"', f'fmu = "{plant}"')
    text += f'\n[fmus.spare]\nfmu = "{plant}"\n'
    (tmp_path / "two.toml").write_text(text)
    with pytest.raises(ScenarioError, match="only once per process"):
        run(load_scenario(tmp_path / "two.toml").with_times(stop_time=0.01), fmu_paths)


def test_fmu_failing_mid_run_is_reported_and_partial_results_kept(tmp_path, fmu_paths, fmu_dir, capsys):
    # a huge gain drives the robot out of its workspace: the plant fails its step
    text = DEFAULT_SCENARIO.read_text().replace('step_size_parameter = "sample_time"',
                                                'step_size_parameter = "sample_time"\n'
                                                '[fmus.controller.parameters]\n"Kp[1]" = 1e7')
    scenario = tmp_path / "unstable.toml"
    scenario.write_text(text.replace("stop_time = 10.0", "stop_time = 1.0"))
    code = main(["run", str(scenario), "--out", str(tmp_path / "o"), "--fmu-dir", fmu_dir])
    err = capsys.readouterr().err
    assert code == 1
    assert "FMU 'plant'" in err and "fmi2DoStep" in err and "at t = " in err
    rows = (tmp_path / "o" / "results.csv").read_text().splitlines()
    assert 2 < len(rows) < 2002
    assert "FMU 'plant'" in (tmp_path / "o" / "error.txt").read_text()


@pytest.mark.parametrize("edit,match", [
    (("[master]", "[master]\nbogus = 1"), "bogus"),
    (("stop_time = 10.0", 'stop_time = "ten"'), "stop_time"),
    (('waypoints = ""', 'waypoints = "0,0,-0.45;0,0,-0.95"'), "out of reach"),
    (('fmu = "DeltaPlant"', 'fmu = "missing/Plant.fmu"'), "missing/Plant.fmu"),
    (('speed = 0.08', 'speed = 0.08\nnot_a_parameter = 1'), "not_a_parameter"),
    (('measured = "plant.theta"', 'measured = "plant.phi"'), "[metrics] measured = 'plant.phi' is not an output"),
    (('torque = "controller.tau"', ''), "[metrics] needs torque"),
    (('measured = "plant.theta"', 'measured = "plant.x"'), "measured 'plant.x' has 1"),
])
def test_bad_scenarios_stop_before_the_run(tmp_path, fmu_dir, capsys, edit, match):
    scenario = tmp_path / "bad.toml"
    scenario.write_text(DEFAULT_SCENARIO.read_text().replace(edit[0], edit[1], 1))
    assert main(["run", str(scenario), "--out", str(tmp_path / "o"), "--fmu-dir", fmu_dir]) == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "o" / "results.csv").exists()


def test_analyze_prints_margins_and_writes_bode(tmp_path, capsys):
    assert main(["analyze", "--out", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "analysis.json").read_text())
    assert all(1 < r["sampled_gain_margin"] < float("inf") and r["sampled_phase_margin_deg"] > 0 for r in doc["joints"])
    assert doc["pid_step_s"] == doc["plant_step_s"] == 5e-4 and doc["coupled_pole_radius"] < 1.0
    assert (tmp_path / "bode.png").exists() and "phase margin" in capsys.readouterr().out


def test_interrupt_keeps_partial_results_and_frees_fmus(fmu_paths):
    def ctrl_c_at_step_100(k, n):
        if k == 100:
            raise KeyboardInterrupt

    with pytest.raises(CosimError, match="interrupted by the user at t = 0.05 s") as err:
        run(load_scenario().with_times(stop_time=1.0), fmu_paths, progress=ctrl_c_at_step_100)
    assert len(err.value.results.time) == 101 and not err.value.results.complete
    again = run(load_scenario().with_times(stop_time=0.01), fmu_paths)   # the freed FMUs load again
    assert again.complete and len(again.time) == 21


def test_the_progress_bar_is_labelled_with_the_command(tmp_path, fmu_dir, capsys):
    """The bar says which command runs (``run [###...``): the sweep's crash report and the fuzz harness tell
    it from a run's last words by that."""
    assert main(["run", "--stop-time", "0.05", "--out", str(tmp_path), "--fmu-dir", fmu_dir]) == 0
    bars = [line for line in capsys.readouterr().err.splitlines() if "% step " in line]
    assert bars and all(line.startswith("run [") for line in bars), bars
