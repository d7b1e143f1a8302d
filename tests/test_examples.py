"""The examples run, and say what they claim (short stop times for speed)."""
import ast
import runpy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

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


def test_examples_make_no_exit_call_of_their_own():
    """The library arranges the process's exit (orchestrator.common.process): no example calls leave or _exit."""
    for path in sorted(EXAMPLES.glob("*.py")):
        tree = ast.parse(path.read_text())
        names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
        names |= {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
        names |= {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
        assert not names & {"leave", "_exit"}, path


@pytest.mark.parametrize("script, args, says", [("01_kinematics.py", [], "round-trip error"),
                                                ("02_in_process_star.py", ["0.2"], "combined:"),
                                                ("03_cosimulation.py", ["0.1"], "201 samples in")])
def test_examples_run_as_scripts_and_end_normally(fmu_paths, tmp_path, script, args, says):
    """Each run from a folder of its own (03 finds the FMUs in build/fmus there), to the end: exit status 0."""
    (tmp_path / "build").mkdir()
    (tmp_path / "build" / "fmus").symlink_to(next(iter(fmu_paths.values())).parent, target_is_directory=True)
    done = subprocess.run([sys.executable, str(EXAMPLES / script), *args], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert says in done.stdout
