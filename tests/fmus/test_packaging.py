"""Each FMU carries its code under a private package name and runs that copy, never the working tree's."""
import sys
import zipfile
from pathlib import Path

import numpy as np

import components.joint_spline as tree_joint_spline
from components.planner import PlannerSettings
from fmus.build import PYTHON_FMUS, is_current, private_name
from orchestrator.fmi.fmi2_cs import Fmi2CoSimulation as Fmu

V3 = lambda name: [f"{name}[{i}]" for i in (1, 2, 3)]  # noqa: E731


def _packed(path):
    with zipfile.ZipFile(path) as z:
        return sorted(n for n in z.namelist() if n.startswith("resources/") and not n.startswith("resources/pythonfmu/"))


def test_no_fmu_ships_a_top_level_components_package(fmu_paths):
    for name, path in fmu_paths.items():
        if name not in PYTHON_FMUS:
            continue
        packed = _packed(path)
        assert not any(n.startswith("resources/components/") for n in packed), name
        package = private_name(name)
        assert package.startswith("deltacosim_0_") and f"resources/{package}/__init__.py" in packed
        assert is_current(name, path)


def test_planner_fmu_runs_its_packed_copy_not_the_working_tree(fmu_paths, monkeypatch):
    want = PlannerSettings().plan().joint.evaluate(0.75)[0]
    # sabotage the working tree's spline in this process: an FMU importing it would output 9 rad
    monkeypatch.setattr(tree_joint_spline.JointPlan, "evaluate", lambda self, t: (np.full(3, 9.0),) * 4)
    with Fmu(fmu_paths["DeltaPlanner"], "planner") as fmu:
        fmu.instantiate(0.0)
        fmu.exit_initialization()
        for k in range(3):
            fmu.do_step(k * 0.25, 0.25)
        got = fmu.get_reals(fmu.refs(V3("theta_ref")))
    np.testing.assert_allclose(got, want, atol=1e-12)
    package = private_name("DeltaPlanner")
    loaded = {m: sys.modules[m] for m in sys.modules if m.startswith(package)}
    assert loaded, "the planner's private package was never imported"
    root = Path(__file__).resolve().parents[2]
    for name, module in loaded.items():
        where = Path(module.__file__)   # an extraction of this FMU (ours, or another master's in this process)
        assert where.parts[-3:-1] == ("resources", package) or where.parts[-2:-1] == ("resources",), where
        assert root not in where.resolve().parents, where


def test_each_fmu_ships_only_the_modules_it_imports(fmu_paths):
    """Every module packed is imported once the FMU has run: nothing is shipped that is not needed."""
    for name in PYTHON_FMUS:
        path = fmu_paths[name]
        with Fmu(path, "probe") as fmu:
            fmu.instantiate(0.0)
            if name == "DeltaPlant":
                for i in (1, 2, 3):
                    fmu.set(f"theta0[{i}]", 0.17135)
            fmu.exit_initialization()
            fmu.do_step(0.0, float(fmu.md.defaultExperiment.stepSize) if name == "DeltaMultibody" else 5e-4)
        package = private_name(name)
        shipped = {Path(n).stem for n in _packed(path) if n.startswith(f"resources/{package}/")} - {"__init__"}
        imported = {m.split(".", 1)[1] for m in sys.modules if m.startswith(package + ".")}
        assert shipped == imported, (name, shipped ^ imported)
