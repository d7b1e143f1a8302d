"""Our FMUs in a second, independent FMI master (libcosim), each stepped alone, equal to fmpy."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from components.dynamics import holding_torque
from components.kinematics import inverse_kinematics
from components.parameters import RobotParameters
from orchestrator.fmi.fmi2_cs import Fmi2CoSimulation as Fmu

pytest.importorskip("libcosimpy")
H, STEPS = 5e-4, 200
THETA0 = inverse_kinematics(RobotParameters(), [0.03, -0.02, -0.47])


def _libcosim(fmu, assignments):
    text = ";".join(f"{k}={v!r}" for k, v in assignments.items())
    out = subprocess.run([sys.executable, str(Path(__file__).with_name("libcosim_run.py")), str(fmu), str(H),
                          str(STEPS), text], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    line = [s for s in out.stdout.splitlines() if s.startswith("RESULT ")]
    assert line, out.stdout[-2000:] + out.stderr[-2000:]
    return json.loads(line[-1][len("RESULT "):])


def _fmpy(fmu_path, assignments):
    with Fmu(fmu_path, "alone") as fmu:
        fmu.instantiate(0.0)
        for k, v in assignments.items():
            fmu.set(k, v)
        fmu.exit_initialization()
        for k in range(STEPS):
            fmu.do_step(k * H, H)
        return {v.name: fmu.get(v.name) for v in fmu.md.modelVariables if v.causality == "output"}


@pytest.mark.parametrize("name", ["DeltaPlanner", "DeltaPlant", "DeltaController"])
def test_libcosim_matches_fmpy(fmu_paths, name):
    assignments = {}
    if name == "DeltaPlant":
        tau = holding_torque(RobotParameters(), THETA0) + np.array([0.05, -0.02, 0.01])
        assignments = {**{f"theta0[{i + 1}]": float(v) for i, v in enumerate(THETA0)},
                       **{f"tau[{i + 1}]": float(v) for i, v in enumerate(tau)}}
    elif name == "DeltaController":
        assignments = {"theta_ref[1]": 0.3, "theta[1]": 0.25, "theta_ref[2]": -0.1, "tau_ff[3]": 0.7}
    ours, theirs = _fmpy(fmu_paths[name], assignments), _libcosim(fmu_paths[name], assignments)
    assert set(ours) == set(theirs)
    for key in ours:
        assert theirs[key] == pytest.approx(ours[key], rel=1e-10, abs=1e-12), key
    assert any(abs(v) > 1e-6 for v in ours.values())
