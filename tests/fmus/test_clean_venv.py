"""The FMUs are self-contained: they run in a fresh venv holding only fmpy and their requirements.txt."""
import json
import subprocess
import venv
import zipfile

import numpy as np
import pytest

from components.cartesian import CartesianPlan, star_waypoints
from components.joint_spline import JointPlan
from components.parameters import RobotParameters

SCRIPT = """
import json, sys
try:  # before the FMU runs (it puts its own copy on sys.path), this project must not be importable
    import components
    print("LEAK")
except ImportError:
    pass
from fmpy import simulate_fmu
res = simulate_fmu(sys.argv[1], stop_time=0.5, output_interval=5e-4, output=["theta_ref[1]", "theta_ref[2]", "theta_ref[3]"])
print("RESULT " + json.dumps([float(res[n][-1]) for n in ("theta_ref[1]", "theta_ref[2]", "theta_ref[3]")]))
"""


def test_planner_runs_in_a_clean_venv(fmu_paths, tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    with zipfile.ZipFile(fmu_paths["DeltaPlanner"]) as z:
        requirements = z.read("resources/requirements.txt").decode().split()
    install = subprocess.run([str(python), "-m", "pip", "install", "-q", "fmpy", *requirements],
                             capture_output=True, text=True, timeout=900)
    if install.returncode != 0:
        pytest.fail(f"could not install fmpy and {requirements} into a clean venv:\n{install.stderr[-2000:]}")
    script = tmp_path / "run.py"
    script.write_text(SCRIPT)
    out = subprocess.run([str(python), str(script), str(fmu_paths["DeltaPlanner"])], capture_output=True,
                         text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    lines = out.stdout.splitlines()
    assert "LEAK" not in lines, "the clean venv could import this project"
    got = json.loads([s for s in lines if s.startswith("RESULT ")][-1][7:])
    P = RobotParameters()
    plan = JointPlan.from_cartesian(P, CartesianPlan.plan(star_waypoints(), 0.08, 1.0), 10)
    np.testing.assert_allclose(got, plan.evaluate(0.5)[0], atol=1e-12)
