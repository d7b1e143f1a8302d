"""A normal install works: the sdist builds a wheel, the wheel installs into a fresh venv (not editable)
and its delta-cosim runs the paper's star from a folder that has no source tree in it."""
import json
import subprocess
import sys
import tarfile
import venv
from pathlib import Path

import numpy as np

from components.closed_loop import simulate
from components.pid import PIDGains
from components.planner import PlannerSettings

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_from_the_sdist_installs_and_runs_the_star(tmp_path):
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
