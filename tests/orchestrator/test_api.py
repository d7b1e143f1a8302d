"""The public face, orchestrator.run and its Results, against what ``delta-cosim run`` writes for the same run."""
import csv
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import orchestrator
from orchestrator.cli import main
from orchestrator.common.errors import ScenarioError
from orchestrator.outputs.results_writer import ResultsWriter

STOP = 0.2                     # s: 401 rows at 0.5 ms
VARYING = ("wall_time_s", "real_time_factor")
"""The metrics that depend on the machine's speed, not on the run."""


@pytest.fixture(scope="module")
def cli_run(fmu_paths, tmp_path_factory):
    """The star for STOP s as the command line writes it: (its folder, the FMU folder)."""
    fmu_dir = next(iter(fmu_paths.values())).parent
    out = tmp_path_factory.mktemp("cli") / "run"
    assert main(["run", "--stop-time", str(STOP), "--out", str(out), "--fmu-dir", str(fmu_dir)]) == 0
    return out, fmu_dir


@pytest.fixture(scope="module")
def api_run(cli_run, tmp_path_factory):
    """The same run through orchestrator.run, with a callable observer and one of the project's observers
    (a ResultsWriter): (Results, the rows the callable received, the ResultsWriter's file)."""
    _, fmu_dir = cli_run
    seen, csv_path = [], tmp_path_factory.mktemp("api") / "results.csv"
    results = orchestrator.run(stop_time=STOP, fmu_dir=fmu_dir, observers=[seen.extend, ResultsWriter(csv_path)])
    return results, seen, csv_path


def _csv(path):
    with open(path, newline="") as fh:
        header, *rows = list(csv.reader(fh))
    return header, [[float(v) for v in row] for row in rows]


def test_results_with_observers_hold_every_row_of_the_cli_results_csv(cli_run, api_run):
    results, _, _ = api_run
    header, rows = _csv(cli_run[0] / "results.csv")
    assert len(rows) == round(STOP / 5e-4) + 1 == len(results.time) == results.data.shape[0]
    assert results.names == header[1:]
    np.testing.assert_array_equal(results.time, [r[0] for r in rows])
    np.testing.assert_array_equal(results.data, [r[1:] for r in rows])


def test_a_callable_observer_gets_exactly_the_rows_results_csv_gets(cli_run, api_run):
    _, seen, _ = api_run
    _, rows = _csv(cli_run[0] / "results.csv")
    assert seen == rows
    assert all(type(v) is float for v in seen[0])


def test_a_project_observer_writes_the_same_results_csv(cli_run, api_run):
    _, _, csv_path = api_run
    assert csv_path.read_bytes() == (cli_run[0] / "results.csv").read_bytes()


def test_metrics_are_those_of_metrics_json(cli_run, api_run):
    results, _, _ = api_run
    written = json.loads((cli_run[0] / "metrics.json").read_text())
    assert list(results.metrics) == list(written)
    assert {k: v for k, v in results.metrics.items() if k not in VARYING} == \
        {k: v for k, v in written.items() if k not in VARYING}
    assert results.metrics["peak_tracking_error_rad"] == written["peak_tracking_error_rad"]


def test_to_pandas_has_the_columns_of_results_csv_and_a_range_index(cli_run, api_run):
    import pandas as pd

    df = api_run[0].to_pandas()
    written = pd.read_csv(cli_run[0] / "results.csv")
    assert list(df.columns) == list(written.columns) and df.columns[0] == "time"
    assert isinstance(df.index, pd.RangeIndex) and df.index.start == 0 and len(df) == len(written)
    pd.testing.assert_frame_equal(df, written, check_exact=True)


def test_vector_is_its_element_columns_side_by_side(api_run):
    results = api_run[0]
    theta = results.vector("plant.theta")
    assert theta.shape == (len(results.time), 3)
    for j in range(3):
        np.testing.assert_array_equal(theta[:, j], results.column(f"plant.theta[{j + 1}]"))
    with pytest.raises(KeyError):
        results.vector("plant.nothing")


def test_plot_draws_one_line_per_element(api_run):
    from matplotlib.figure import Figure

    results = api_run[0]
    fig = results.plot("plant.theta", "planner.theta_ref")
    assert isinstance(fig, Figure)
    lines = fig.axes[0].get_lines()
    assert [line.get_label() for line in lines] == [f"plant.theta[{j}]" for j in (1, 2, 3)] + \
        [f"planner.theta_ref[{j}]" for j in (1, 2, 3)]
    np.testing.assert_array_equal(lines[1].get_ydata(), results.column("plant.theta[2]"))
    np.testing.assert_array_equal(lines[0].get_xdata(), results.time)
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_keep_false_keeps_no_rows_but_observers_and_metrics_see_them_all(cli_run):
    seen = []
    results = orchestrator.run(stop_time=0.1, fmu_dir=cli_run[1], observers=[seen.extend], keep=False)
    assert len(results.time) == 0 and results.data.shape == (0, len(results.names))
    assert len(seen) == results.rows_seen == 201
    assert results.metrics["steps"] == 200 and len(results.metrics["peak_tracking_error_rad"]) == 3


def test_a_mode_a_plant_and_a_scenario_object(cli_run):
    scenario = orchestrator.load_scenario(None, stop_time=0.05)
    results = orchestrator.run(scenario, mode="cartesian", plant="DeltaPlantNative", fmu_dir=cli_run[1])
    assert results.metrics["mode"] == "cartesian" and results.metrics["steps"] == 100
    with pytest.raises(ScenarioError, match="^plant nothing.fmu: no such FMU file") as caught:
        orchestrator.run(scenario, plant="nothing.fmu", fmu_dir=cli_run[1])
    assert caught.value.argument == "plant"


def test_a_failed_run_keeps_its_rows_in_the_error(cli_run, test_fmu):
    """The NaN plant of tests/reliability: the CosimError's results hold every row before the NaN at 0.1 s."""
    seen = []
    with pytest.raises(orchestrator.CosimError, match="theta.2. = nan is not finite") as caught:
        orchestrator.run(stop_time=0.5, plant=str(test_fmu("reliability/nan_plant_fmu.py")), fmu_dir=cli_run[1],
                         observers=[seen.extend])
    kept = caught.value.results
    assert isinstance(kept, orchestrator.Results) and not kept.complete
    assert len(kept.time) == len(seen) == 200 and kept.time[-1] == 0.0995
    np.testing.assert_array_equal(kept.data, [row[1:] for row in seen])


def test_built_in_scenarios_by_name():
    assert set(orchestrator.builtin_scenarios()) == {"star", "star_elastic", "star_multibody", "star_time_optimal"}
    scenario = orchestrator.load_scenario("star_multibody", stop_time=0.5)
    assert scenario.source.endswith("star_multibody.toml") and scenario.stop_time == 0.5
    assert scenario.fmu("plant").fmu == "DeltaMultibody"
    with pytest.raises(ScenarioError, match=r"'stra': no such file, nor a built-in scenario \(star, ") as caught:
        orchestrator.run("stra")
    assert caught.value.argument == "scenario"


def test_a_missing_extra_stops_with_one_line_naming_it(monkeypatch, tmp_path):
    import importlib.util

    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "mujoco" else find_spec(name, *a))
    with pytest.raises(ScenarioError) as caught:
        orchestrator.run("star_multibody", fmu_dir=tmp_path / "fmus")
    said = str(caught.value)
    assert "\n" not in said and "DeltaMultibody" in said and "mujoco" in said and "[multibody]" in said
    assert not (tmp_path / "fmus").exists() or not any((tmp_path / "fmus").iterdir())


def _python(code: str, **env) -> str:
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                          env={**os.environ, **env})
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def test_importing_the_package_imports_no_heavy_module():
    said = _python("import sys; import orchestrator as o; o.__all__; "
                   "print(sorted(m for m in ('numpy', 'pandas', 'matplotlib', 'fmpy', 'scipy') if m in sys.modules))")
    assert said.strip() == "[]"
    said = _python("import sys; import orchestrator as o; o.Results; o.run; "
                   "print(sorted(m for m in ('pandas', 'matplotlib') if m in sys.modules))")
    assert said.strip() == "[]"


@pytest.mark.parametrize("backend", ["pdf", "module://matplotlib_inline.backend_inline"])
def test_drawing_leaves_matplotlib_backend_as_it_was(backend, tmp_path):
    """The library's figures (saved to files) and Results.plot draw on the process's backend."""
    code = f"""
import matplotlib, numpy as np
from orchestrator.outputs import plots
from orchestrator.results import Results
data = plots.PlotData({{}}, 0.1)
data.start(["a.x", "a.y"], 4)
data.chunk(np.arange(5), np.arange(5) * 0.1, np.ones((5, 2)))
plots.outputs_plot(data, {str(tmp_path)!r})
fig = Results(["a.x[1]", "a.x[2]"], np.arange(3.0), np.ones((3, 2))).plot("a.x")
print(matplotlib.get_backend(), len(fig.axes[0].get_lines()))
"""
    said = _python(code, MPLBACKEND=backend).split()
    assert said == [backend, "2"]
    assert (tmp_path / "outputs.png").stat().st_size > 0
