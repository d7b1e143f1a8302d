"""The examples run, and say what they claim (short stop times for speed)."""
import runpy
from pathlib import Path

import numpy as np

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(name):
    return runpy.run_path(str(EXAMPLES / name))


def test_kinematics_example_round_trip():
    assert _load("01_kinematics.py")["main"]() < 1e-12


def test_in_process_example_combined_is_smoother():
    rates = _load("02_in_process_star.py")["main"](2.5)
    assert np.all(rates["combined"] < rates["cartesian"])


def test_cosimulation_example(fmu_paths):
    fmu_dir = next(iter(fmu_paths.values())).parent
    results = _load("03_cosimulation.py")["main"](0.1, fmu_dir)
    assert len(results.time) == 201
    assert np.max(np.abs(results.vector("planner.theta_ref") - results.vector("plant.theta"))) < 5e-3


def test_sweep_example_is_the_grid_product_plus_its_samples():
    from orchestrator.tools.sweep import SweepSpec, expand

    runs = expand(SweepSpec.load(EXAMPLES / "sweep.toml"))
    assert len(runs) == 2 * 3 + 4
    assert {(r.values["planner.mode"], r.values["planner.speed"]) for r in runs[:6]} == {
        (m, v) for m in ("cartesian", "combined") for v in (0.06, 0.08, 0.10)}
    assert all(0.0 <= r.values["plant.payload"] < 0.5 for r in runs[6:])
