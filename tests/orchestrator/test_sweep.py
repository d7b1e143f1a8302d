"""delta-cosim sweep: a small sweep on a real Dask LocalCluster, each run a real co-simulation in its own process."""
import csv
import itertools
import json
import math
import shutil
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from components.pid import PAPER_KP
from orchestrator.tools import sweep
from orchestrator.cli import main
from orchestrator.system.load import load_scenario
from orchestrator.system.scenario import DEFAULT_SCENARIO, ScenarioError

pytest.importorskip("distributed")

STOP = 0.5       # s of simulated time per run: short runs keep the test in seconds
UNSTABLE = 1e5   # N*m/rad on joint 1: drives the robot out of its workspace within 0.1 s
SPEC = f"""
scenario = "short.toml"
[grid]
"planner.mode" = ["cartesian", "combined"]
"controller.Kp[1]" = [{PAPER_KP[0]}, {UNSTABLE}]
[random]
samples = 2
seed = 7
"plant.payload" = {{ low = 0.0, high = 0.5 }}
"""
NOT_COMPARED = {"wall_time_s", "real_time_factor"}   # wall-clock figures differ from run to run


@pytest.fixture(scope="module")
def fmu_dir(fmu_paths):
    return str(next(iter(fmu_paths.values())).parent)


def _read(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _direct_metrics(tmp, fmu_dir, name, extra_toml="", mode=None):
    """metrics.json of `delta-cosim run` on the star with stop time STOP and the given parameter TOML appended."""
    scenario = tmp / f"{name}.toml"
    scenario.write_text(DEFAULT_SCENARIO.read_text().replace("stop_time = 10.0", f"stop_time = {STOP}") + extra_toml)
    args = ["run", str(scenario), "--out", str(tmp / name), "--fmu-dir", fmu_dir] + (["--mode", mode] if mode else [])
    assert main(args) == 0
    return json.loads((tmp / name / "metrics.json").read_text())


def _assert_row_has_metrics(row, metrics):
    for key, value in metrics.items():
        if key in NOT_COMPARED:
            continue
        cells = sweep.flatten_metrics({key: value})
        for column, expected in cells.items():
            got = row[column]
            if expected is None:            # e.g. stopped_at_s of a run that no FMU stopped
                assert got == "", column
            elif isinstance(expected, str):
                assert got == expected, column
            else:   # exactly: the same deterministic co-simulation, written with repr
                assert float(got) == expected, (column, got, expected)


@pytest.fixture(scope="module")
def swept(tmp_path_factory, fmu_dir):
    tmp = tmp_path_factory.mktemp("sweep")
    (tmp / "short.toml").write_text(DEFAULT_SCENARIO.read_text().replace("stop_time = 10.0", f"stop_time = {STOP}"))
    (tmp / "spec.toml").write_text(SPEC)
    code = main(["sweep", str(tmp / "spec.toml"), "--out", str(tmp / "out"), "--workers", "2", "--fmu-dir", fmu_dir])
    return tmp, code, _read(tmp / "out" / "sweep.csv")


def test_rows_hold_the_grid_product_then_the_seeded_samples(swept):
    tmp, _, rows = swept
    assert [int(r["run"]) for r in rows] == list(range(6))   # ordered by run index, whatever the finishing order
    assert [r["sample"] for r in rows] == ["grid"] * 4 + ["random"] * 2
    grid = [(r["planner.mode"], float(r["controller.Kp[1]"])) for r in rows[:4]]
    assert grid == list(itertools.product(["cartesian", "combined"], [PAPER_KP[0], UNSTABLE]))
    rng = np.random.default_rng(7)
    assert [float(r["plant.payload"]) for r in rows[4:]] == [rng.uniform(0.0, 0.5) for _ in range(2)]
    # a run not sweeping a parameter uses the scenario's value, else the FMU's start value
    assert all(float(r["plant.payload"]) == 0.0 for r in rows[:4])
    assert all(r["planner.mode"] == "combined" and float(r["controller.Kp[1]"]) == PAPER_KP[0] for r in rows[4:])
    assert all(float(r["wall_time_s"]) > 0 for r in rows)


def test_failed_runs_are_recorded_with_their_error_and_exit_status_1(swept):
    _, code, rows = swept
    assert code == 1
    for r in rows:
        unstable = float(r["controller.Kp[1]"]) == UNSTABLE
        if unstable:
            assert r["status"].startswith("FMU 'plant': fmi2DoStep failed at t = ")
            assert "left its workspace" in r["status"] and "\n" not in r["status"]
            assert r["exit_code"] == "1" and r["peak_tracking_error_rad[1]"] == ""
        else:
            assert r["status"] == "ok" and r["exit_code"] == "0"


def test_metrics_equal_a_direct_run_with_the_same_parameters(swept, tmp_path, fmu_dir):
    _, _, rows = swept
    cartesian = _direct_metrics(tmp_path, fmu_dir, "cartesian", mode="cartesian")
    assert set(sweep.flatten_metrics(cartesian)) <= set(rows[0])   # every metric of metrics.json is a column
    _assert_row_has_metrics(rows[0], cartesian)
    payload = float(rows[5]["plant.payload"])
    loaded = _direct_metrics(tmp_path, fmu_dir, "payload", f"\n[fmus.plant.parameters]\npayload = {payload!r}\n")
    _assert_row_has_metrics(rows[5], loaded)
    assert loaded["peak_tracking_error_rad"] != cartesian["peak_tracking_error_rad"]   # the payload was really set


def test_plot_and_the_runs_scenarios_are_written(swept):
    tmp, _, rows = swept
    assert (tmp / "out" / "sweep.png").read_bytes()[:4] == b"\x89PNG"
    scenario = load_scenario(tmp / "out" / "runs" / "5.toml")   # `delta-cosim run` reruns any one run
    assert scenario.fmu("plant").parameters["payload"] == float(rows[5]["plant.payload"])
    assert scenario.stop_time == STOP and scenario.fmu("planner").fmu == "DeltaPlanner"


@pytest.mark.parametrize("spec,match", [
    ('[grid]\n"plant.bogus" = [1.0, 2.0]', "has no variable 'bogus'"),
    ('[grid]\n"robot.payload" = [1.0]', "no FMU instance 'robot'"),
    ('[grid]\n"plant.payload" = ["heavy"]', "does not fit the Real parameter 'plant.payload'"),
    ('[grid]\n"plant.theta[1]" = [0.1]', "is not a parameter"),
    ('[random]\nsamples = 3\n"planner.mode" = { low = 0, high = 1 }', "use { choices = [...] }"),
    ('[random]\nsamples = 3\n"plant.payload" = { low = 0.5, high = 0.1 }', "low < high"),
    ('[grid]\n"plant.payload" = [0.1]\n[random]\nsamples = 1\n"plant.payload" = { choices = [0.2] }',
     "in both [grid] and [random]"),
    ('stop_time = 0.00025\n[grid]\n"plant.payload" = [0.1]', "whole number of steps"),
    ('[grid]\n"plant.payload" = 0.1', "must be a list"),
    ('speed = 1\n[grid]\n"plant.payload" = [0.1]', "unknown key(s) ['speed']"),
    ('scenario = "missing.toml"\n[grid]\n"plant.payload" = [0.1]', "scenario file not found"),
    ("", "nothing to sweep"),
])
def test_bad_spec_is_refused_with_2_before_any_run(tmp_path, fmu_dir, capsys, spec, match):
    (tmp_path / "spec.toml").write_text(spec)
    out = tmp_path / "out"
    assert main(["sweep", str(tmp_path / "spec.toml"), "--out", str(out), "--fmu-dir", fmu_dir]) == 2
    assert match in capsys.readouterr().err
    assert not out.exists()   # no run started, nothing written


def test_grid_and_samples_add_up():
    spec = sweep.SweepSpec.parse(tomllib.loads("""
[grid]
"planner.mode"  = ["cartesian", "combined"]
"planner.speed" = [0.06, 0.08, 0.10]
[random]
samples = 20
seed = 1
"plant.payload" = { low = 0.0, high = 0.5 }
"planner.samples_per_segment" = { choices = [5, 10] }
"""))
    runs = sweep.expand(spec)
    assert len(runs) == 26 and [r.index for r in runs] == list(range(26))
    assert runs[1].values == {"planner.mode": "cartesian", "planner.speed": 0.08}   # the last key varies fastest
    assert all(0.0 <= r.values["plant.payload"] < 0.5 and r.values["planner.samples_per_segment"] in (5, 10)
               for r in runs[6:])
    assert [r.values for r in sweep.expand(spec)] == [r.values for r in runs]   # seeded


def test_toml_text_round_trips():
    doc = tomllib.loads(DEFAULT_SCENARIO.read_text())
    doc["fmus"]["plant"]["parameters"] = {"Kp[1]": 1e-05, "name": 'a "quoted"\tvalue\x7f\u00e9', "on": True,
                                          "n": -3, "big": float("inf")}
    assert tomllib.loads(sweep.toml_text(doc)) == doc


def test_runs_on_an_existing_cluster_with_the_fmus_shipped(tmp_path, fmu_dir):
    """Workers in other processes, reached over TCP; the FMU files the sweep read (ours, and a plant given by
    a path relative to the scenario) are deleted before it runs, so the workers can only have the shipped bytes."""
    from distributed import LocalCluster

    own, vendor = tmp_path / "fmus", tmp_path / "vendor"
    shutil.copytree(fmu_dir, own)
    vendor.mkdir()
    shutil.copy(own / "DeltaPlant.fmu", vendor / "Plant.fmu")
    (tmp_path / "s.toml").write_text(DEFAULT_SCENARIO.read_text().replace('fmu = "DeltaPlant"',
                                                                          'fmu = "vendor/Plant.fmu"'))
    (tmp_path / "spec.toml").write_text(f'scenario = "s.toml"\nstop_time = {STOP}\n[grid]\n'
                                        f'"planner.mode" = ["cartesian"]\n"plant.payload" = [0.0, 0.25]')
    prepared = sweep.prepare(sweep.SweepSpec.load(tmp_path / "spec.toml"), own)
    assert sorted(prepared.fmus) == ["DeltaController.fmu", "DeltaPlanner.fmu", "file1_Plant.fmu"]
    shutil.rmtree(own)
    shutil.rmtree(vendor)
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=True, protocol="tcp", dashboard_address=None) as c:
        table = sweep.run_sweep(prepared, tmp_path / "out", scheduler=c.scheduler_address)
    rows = _read(tmp_path / "out" / "sweep.csv")
    assert not table.failed and [r["status"] for r in rows] == ["ok", "ok"]
    _assert_row_has_metrics(rows[0], _direct_metrics(tmp_path, fmu_dir, "cartesian", mode="cartesian"))
    assert float(rows[1]["peak_torque_Nm[1]"]) > float(rows[0]["peak_torque_Nm[1]"])   # the heavier robot


def test_a_scheduler_that_is_not_there_is_refused_with_2(tmp_path, fmu_dir, capsys):
    import dask

    (tmp_path / "spec.toml").write_text('[grid]\n"plant.payload" = [0.0]')
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):   # a port on this machine nobody serves
        code = main(["sweep", str(tmp_path / "spec.toml"), "--out", str(tmp_path / "out"), "--fmu-dir", fmu_dir,
                     "--scheduler", "tcp://127.0.0.1:9"])
    assert code == 2 and "cannot reach a Dask scheduler" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_run_past_its_timeout_is_stopped_and_recorded(tmp_path, fmu_dir):
    (tmp_path / "spec.toml").write_text('timeout = 0.05\n[grid]\n"plant.payload" = [0.0, 0.1]')
    assert main(["sweep", str(tmp_path / "spec.toml"), "--out", str(tmp_path / "out"), "--fmu-dir", fmu_dir]) == 1
    rows = _read(tmp_path / "out" / "sweep.csv")
    assert [r["status"] for r in rows] == ["timed out: still running after 0.05 s, stopped"] * 2


def test_a_killed_run_says_by_what():
    assert sweep.crash(-11, "run [###] 10%\nlast words\n") == "the run's process was killed by SIGSEGV: last words"
    assert sweep.crash(134, "") == "the run's process exited with status 134"


def test_the_run_and_the_runner_do_not_import_dask():
    code = ("import sys, orchestrator.cli, orchestrator.tools.sweep; "
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'dask', 'distributed'}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_spec_errors_name_the_file_and_value():
    with pytest.raises(ScenarioError, match=r"spec.toml: \[random\].samples = -1"):
        sweep.SweepSpec.parse({"random": {"samples": -1, "plant.payload": {"low": 0, "high": 1}}}, "spec.toml")
    with pytest.raises(ScenarioError, match=r"timeout = 0"):
        sweep.SweepSpec.parse({"timeout": 0, "grid": {"plant.payload": [0.1]}}, "spec.toml")
    assert math.isclose(sweep.SweepSpec.parse({"stop_time": 2, "grid": {"p.x": [1]}}).stop_time, 2.0)
