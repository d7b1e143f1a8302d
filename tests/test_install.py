"""A normal install works: the sdist builds a wheel, the wheel installs into a fresh venv (not editable)
and its delta-cosim runs the paper's star from a folder that has no source tree in it."""
import json
import subprocess
import sys
import tarfile
import venv
from pathlib import Path

import numpy as np
import pytest

from components.closed_loop import simulate
from components.pid import PIDGains
from components.planner import PlannerSettings

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A fresh venv with the wheel built from the sdist installed in it (not editable, no extra): its folder."""
    tmp_path = tmp_path_factory.mktemp("install")
    dist = tmp_path / "dist"
    built = subprocess.run([sys.executable, "-m", "build", "-q", "--outdir", str(dist), str(ROOT)],
                           capture_output=True, text=True, timeout=900)
    assert built.returncode == 0, built.stderr[-3000:]
    (sdist,), (wheel,) = dist.glob("*.tar.gz"), dist.glob("*.whl")   # the wheel is built from the sdist
    with tarfile.open(sdist) as tar:
        names = {Path(*Path(n).parts[1:]).as_posix() for n in tar.getnames()}
    assert {"fmus/sources/delta_planner_fmu.py", "orchestrator/scenarios/star.toml", "tests/conftest.py"} <= names
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    pip = subprocess.run([str(env_dir / "bin" / "python"), "-m", "pip", "install", "-q", str(wheel)],
                         capture_output=True, text=True, timeout=900)
    assert pip.returncode == 0, pip.stderr[-3000:]
    return env_dir


def test_wheel_from_the_sdist_installs_and_runs_the_star(installed, tmp_path):
    env_dir = installed
    work = tmp_path / "elsewhere"
    work.mkdir()
    out = subprocess.run([str(env_dir / "bin" / "delta-cosim"), "run"], cwd=work, capture_output=True, text=True,
                         timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    metrics = json.loads((work / "out" / "run" / "metrics.json").read_text())
    assert metrics["steps"] == 20000
    assert (work / "build" / "fmus" / "DeltaPlanner.fmu").is_file()
    # the installed tool's star equals the in-process loop on this tree's components
    reference = simulate(PlannerSettings().robot, PlannerSettings().plan(), PIDGains(), 10.0)
    want = np.max(np.abs(reference["theta_ref"] - reference["theta"]), axis=0)
    np.testing.assert_allclose(metrics["peak_tracking_error_rad"], want, rtol=1e-9)


SNIPPET = """
import json
import orchestrator as package
from orchestrator import ScenarioError, run
r = run(stop_time=0.2)
df = r.to_pandas()
fig = r.plot("plant.theta", "planner.theta_ref")
try:
    run("star_multibody")
except ScenarioError as exc:
    refused = str(exc)
print(json.dumps({"rows": len(df), "columns": list(df.columns), "lines": len(fig.axes[0].lines),
                  "metrics": r.metrics, "refused": refused, "package": package.__file__}))
"""


def test_the_installed_package_runs_the_python_snippet(installed, tmp_path):
    """orchestrator.run from the wheel, in a folder with no source tree: the built-in scenarios and FMU sources
    are package data; the multibody scenario, its extra not installed, stops with one line naming it."""
    done = subprocess.run([str(installed / "bin" / "python"), "-c", SNIPPET], cwd=tmp_path, capture_output=True,
                          text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    said = json.loads(done.stdout.splitlines()[-1])
    assert Path(said["package"]).is_relative_to(installed)
    assert said["rows"] == 401 and said["columns"][0] == "time" and len(said["columns"]) == 28
    assert said["lines"] == 6 and said["metrics"]["steps"] == 400
    assert (tmp_path / "build" / "fmus" / "DeltaPlanner.fmu").is_file()
    assert "\n" not in said["refused"] and "mujoco" in said["refused"] and "[multibody]" in said["refused"]
    reference = simulate(PlannerSettings().robot, PlannerSettings().plan(), PIDGains(), 0.2)
    want = np.max(np.abs(reference["theta_ref"] - reference["theta"]), axis=0)
    np.testing.assert_allclose(said["metrics"]["peak_tracking_error_rad"], want, rtol=1e-9)
