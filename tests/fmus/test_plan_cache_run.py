"""The planner FMU with the plan cache (components.plan_cache): a second run, in a fresh process, loads the
first run's plan instead of planning, so it never imports scipy, and records the same rows bit for bit."""
import json
import os
import subprocess
import sys
from pathlib import Path

RUN = """
import hashlib, json, sys
import orchestrator
results = orchestrator.run(stop_time=0.2, fmu_dir={fmu_dir!r})
print("RESULT " + json.dumps({{"scipy": sorted(m for m in sys.modules if m == "scipy" or m.startswith("scipy.")),
                              "rows": len(results.data), "complete": results.complete, "names": results.names,
                              "digest": hashlib.sha256(results.time.tobytes() + results.data.tobytes()).hexdigest(),
                              "calculated": results.calculated}}))
"""


def _run(fmu_dir, cache: Path) -> dict:
    out = subprocess.run([sys.executable, "-c", RUN.format(fmu_dir=str(fmu_dir))], capture_output=True, text=True,
                         timeout=300, env={**os.environ, "DELTA_COSIM_CACHE": str(cache)})
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads([s for s in out.stdout.splitlines() if s.startswith("RESULT ")][-1][7:])


def test_a_warm_run_loads_the_plan_without_scipy_and_records_the_same_rows(fmu_paths, tmp_path):
    fmu_dir = Path(fmu_paths["DeltaPlanner"]).parent
    cache = tmp_path / "cache"
    cold = _run(fmu_dir, cache)
    assert "scipy.interpolate" in cold["scipy"], "the cold run did not plan (nothing to compare with)"
    entries = list((cache / "plans").glob("*.plan"))
    assert len(entries) == 1, "the planner FMU did not keep its plan"
    warm = _run(fmu_dir, cache)
    assert warm["scipy"] == [], f"the warm run imported {warm['scipy']}"
    assert cold["complete"] and warm["complete"] and cold["rows"] == warm["rows"] == 401
    assert (warm["names"], warm["digest"], warm["calculated"]) == (cold["names"], cold["digest"], cold["calculated"])
    assert list((cache / "plans").glob("*.plan")) == entries

    entries[0].write_bytes(entries[0].read_bytes()[:1000])     # a truncated entry: planned again, rewritten
    again = _run(fmu_dir, cache)
    assert "scipy.interpolate" in again["scipy"] and again["digest"] == cold["digest"]
    assert _run(fmu_dir, cache)["scipy"] == []
