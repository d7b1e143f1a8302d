"""Each FMU answers NaN, inf and huge values, wrong types and calls out of order with an FMI status and a
log line, and never takes its host down (each FMU is abused in its own process)."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


def _abuse(path):
    out = subprocess.run([sys.executable, str(HERE / "fmu_abuse.py"), str(path)], capture_output=True, text=True,
                         timeout=600)
    started = [json.loads(s[5:]) for s in out.stdout.splitlines() if s.startswith("CASE ")]
    results = [json.loads(s[7:]) for s in out.stdout.splitlines() if s.startswith("RESULT ")]
    assert out.returncode == 0 and out.stdout.rstrip().endswith("DONE"), (
        f"the host died (status {out.returncode}) during case {started[-1] if started else None!r}:\n"
        f"{out.stderr[-2000:]}")
    return results


@pytest.mark.parametrize("name", ["DeltaPlanner", "DeltaController", "DeltaPlant"])
def test_every_abuse_is_answered_and_the_host_lives(fmu_paths, name):
    results = _abuse(fmu_paths[name])
    assert len(results) > 50
    unanswered = [r for r in results if r["verdict"] != "answered"]
    assert unanswered == [], unanswered[:3]
    statuses = [c["status"] for r in results for c in r["calls"]]
    assert statuses.count(0) > 0 and any(s in (2, 3, 4) for s in statuses)   # it was really abused
    for r in results:
        if r["case"].startswith("input ") and "nan" in r["case"]:   # a NaN input: discard, naming it
            variable = r["case"].split()[1]
            step = next(c for c in r["calls"] if c["call"].startswith("fmi2DoStep"))
            assert step["status"] == 2 and variable in step["log"] and "not finite" in step["log"], r
