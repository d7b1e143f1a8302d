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
