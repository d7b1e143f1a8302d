"""The paper's star on the multibody plant, through its port map, from the scenario file alone."""
import json

import numpy as np

from orchestrator.cli import main
from orchestrator.cosim.recording import signal_columns

SCENARIO = "orchestrator/scenarios/star_multibody.toml"


def test_star_runs_on_the_multibody_plant_with_errors_of_the_lumped_plants_order(tmp_path, fmu_paths):
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    assert main(["run", str(root / SCENARIO), "--out", str(tmp_path / "mb"), "--fmu-dir", fmu_dir]) == 0
    lumped = (root / SCENARIO).read_text().replace('fmu = "DeltaMultibody"', 'fmu = "DeltaPlant"\nstep_size = 1e-3')
    lumped = lumped[:lumped.index("[fmus.plant.ports]")] + lumped[lumped.index("[[connections]]"):]
    (tmp_path / "lumped.toml").write_text(lumped)
    assert main(["run", str(tmp_path / "lumped.toml"), "--out", str(tmp_path / "lp"), "--fmu-dir", fmu_dir]) == 0
    mb, lp = (json.loads((tmp_path / d / "metrics.json").read_text()) for d in ("mb", "lp"))
    assert mb["fmu_steps_s"] == {"planner": 5e-4, "controller": 1e-3, "plant": 1e-3}
    ratio = np.array(mb["peak_tracking_error_rad"]) / np.array(lp["peak_tracking_error_rad"])
    assert np.all((0.8 < ratio) & (ratio < 1.3)), ratio
    data = np.genfromtxt(tmp_path / "mb" / "results.csv", delimiter=",", names=True, max_rows=20001)
    header = (tmp_path / "mb" / "results.csv").read_text().splitlines()[0].split(",")
    closure = data[data.dtype.names[signal_columns(header, "plant.closure_error")[0]]]
    assert np.max(closure) * 1e-3 < 1e-6          # the closed chains stay closed: mm -> m
