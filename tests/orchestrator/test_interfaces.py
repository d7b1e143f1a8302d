"""The star on every interface of the native plant: FMI 2.0 co-simulation, FMI 2.0 model exchange (integrated
by the master), FMI 3.0 co-simulation; each gives DeltaPlant's trajectory at its stated tolerance."""
import numpy as np
import pytest

from orchestrator.cli import main
from orchestrator.fmi.integration import DEFAULT_TOLERANCE
from orchestrator.cosim.master import CosimError, run
from orchestrator.system.load import load_scenario
from orchestrator.system.scenario import DEFAULT_SCENARIO


@pytest.fixture(scope="module")
def reference(fmu_paths):
    return run(load_scenario(), fmu_paths)          # the whole star on the pythonfmu DeltaPlant


@pytest.mark.parametrize("plant,interface,tolerance", [
    ("DeltaPlantNative", "co_simulation", 1e-12),
    ("DeltaPlantNative3", "", 1e-12),
    ("DeltaPlantNative", "model_exchange", 1e-6),    # CVode at relative tolerance 1e-8 against RK4 at 0.5 ms
])
def test_star_on_each_interface_gives_deltaplants_trajectory(fmu_paths, reference, plant, interface, tolerance):
    assert DEFAULT_TOLERANCE == 1e-8
    res = run(load_scenario().with_fmu("plant", str(fmu_paths[plant]), interface), fmu_paths)
    assert res.complete and len(res.time) == 20001
    error = np.max(np.abs(res.vector("plant.theta") - reference.vector("plant.theta")))
    assert error < tolerance, error
    if interface == "model_exchange":
        assert error > 1e-12            # really integrated by CVode, not stepped by the FMU's own RK4


def test_cli_takes_the_plant_interface(tmp_path, fmu_paths, capsys):
    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    assert main(["run", "--stop-time", "0.1", "--plant", str(fmu_paths["DeltaPlantNative"]), "--plant-interface",
                 "model_exchange", "--out", str(tmp_path / "me"), "--fmu-dir", fmu_dir]) == 0
    capsys.readouterr()
    # our pythonfmu plant has no model exchange interface: refused before the run, in one line
    assert main(["run", "--stop-time", "0.1", "--plant", str(fmu_paths["DeltaPlant"]), "--plant-interface",
                 "model_exchange", "--out", str(tmp_path / "no"), "--fmu-dir", fmu_dir]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "has no modelExchange interface; it offers co_simulation" in err[0], err


def test_plant_named_by_model_is_built_where_asked_and_run(tmp_path, fmu_paths, capsys):
    """``--plant DeltaPlantNative3`` (a name, not a file) builds it into --fmu-dir and runs the star on it,
    with the trajectory of the built FMU file given by path."""
    fmu_dir = tmp_path / "fmus"
    assert main(["run", "--stop-time", "0.05", "--plant", "DeltaPlantNative3", "--out", str(tmp_path / "a"),
                 "--fmu-dir", str(fmu_dir)]) == 0
    assert "building DeltaPlanner, DeltaController, DeltaPlantNative3" in capsys.readouterr().err
    assert (fmu_dir / "DeltaPlantNative3.fmu").is_file()
    assert main(["run", "--stop-time", "0.05", "--plant", str(fmu_paths["DeltaPlantNative3"]), "--out",
                 str(tmp_path / "b"), "--fmu-dir", str(fmu_dir)]) == 0
    assert (tmp_path / "a" / "results.csv").read_text() == (tmp_path / "b" / "results.csv").read_text()
    assert main(["run", "--plant", "DeltaPlantNativ", "--out", str(tmp_path / "c"), "--fmu-dir", str(fmu_dir)]) == 2
    assert "--plant DeltaPlantNativ: no such FMU file, nor one of our FMUs" in capsys.readouterr().err


def test_a_failing_integration_names_the_fmu_the_solver_and_the_time(tmp_path, fmu_paths):
    text = DEFAULT_SCENARIO.read_text().replace('step_size_parameter = "sample_time"',
                                                'step_size_parameter = "sample_time"\n'
                                                '[fmus.controller.parameters]\n"Kp[1]" = 1e7')
    text = text.replace('fmu = "DeltaPlant"', f'fmu = "{fmu_paths["DeltaPlantNative"]}"\ninterface = "model_exchange"')
    (tmp_path / "s.toml").write_text(text.replace("stop_time = 10.0", "stop_time = 1.0"))
    with pytest.raises(CosimError) as err:
        run(load_scenario(tmp_path / "s.toml"), fmu_paths)
    text = str(err.value)
    assert "FMU 'plant'" in text and "at t = " in text and ("CVode" in text or "fmi2" in text), text
    assert len(err.value.results.time) > 1
