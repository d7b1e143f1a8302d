"""One OSP system structure run two ways, for the tests that compare them: in libcosim (libcosimpy, in a process of
its own: tests/fmus/libcosim_osp.py) and by ``delta-cosim run``."""
import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestrator.cli import main

LIBCOSIM = Path(__file__).resolve().parent / "fmus" / "libcosim_osp.py"
ECCO = {"SafetyFactor": 0.8, "StepSize": 1e-3, "MinimumStepSize": 1e-5, "MaximumStepSize": 0.05,
        "MinimumChangeRate": 0.2, "MaximumChangeRate": 1.5, "ProportionalGain": 0.2, "IntegralGain": 0.15,
        "RelativeTolerance": 1e-4, "AbsoluteTolerance": 1e-4}
"""An ``<EccoConfiguration>``'s ten settings (s for the step sizes), as the tests write them."""


def ecco_configuration(settings: dict = ECCO) -> str:
    """``settings`` as an ``<EccoConfiguration>`` element."""
    return "<EccoConfiguration>" + "".join(f"<{k}>{v!r}</{k}>" for k, v in settings.items()) + "</EccoConfiguration>"


def libcosim_run(structure: Path, steps: int, names: list) -> dict:
    """libcosim's run of ``structure`` over ``steps`` steps: {"series": [[each of ``names``] after each step],
    "times_ns": [the time after each step, ns]}."""
    pytest.importorskip("libcosimpy")
    done = subprocess.run([sys.executable, str(LIBCOSIM), str(structure), str(steps), *names], capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads([s for s in done.stdout.splitlines() if s.startswith("RESULT ")][-1][7:])


def our_run(structure: Path, out: Path, names: list) -> tuple:
    """(rows of [time, each of ``names``], metrics.json) of ``delta-cosim run structure --out out``."""
    assert main(["run", str(structure), "--out", str(out)]) == 0
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    column = {name: i for i, name in enumerate(rows[0])}
    data = np.array([[float(r[0])] + [float(r[column[n]]) for n in names] for r in rows[1:]])
    return data, json.loads((out / "metrics.json").read_text())
