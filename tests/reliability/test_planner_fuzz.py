"""Seeded fuzz of the planner (1,000 cases): a finite plan through every waypoint, or an error naming the value.

The same cases go through the components and through the planner FMU (in a subprocess, so that a
crash could not take this process down); both must give the same verdict on every case.
"""
import json
import subprocess
import sys
from pathlib import Path

import pytest
from fuzz_cases import cases
from planner_check import check_reference, check_refusal

from components.kinematics import WorkspaceError
from components.parameters import ParameterError
from components.planner import PlannerSettings

SEED, COUNT = 20261213, 1000
HERE = Path(__file__).resolve().parent


def _components_verdicts():
    verdicts = []
    for kind, params, needle in cases(SEED, COUNT):
        try:
            settings = PlannerSettings.from_parameters(params)
            reference = settings.plan()
        except (ParameterError, WorkspaceError) as exc:
            check_refusal(str(exc), kind, needle)
            verdicts.append("refused")
            continue
        assert needle is None, f"malformed case planned: {params}"
        check_reference(reference, settings.robot)
        verdicts.append("planned")
    return verdicts


@pytest.fixture(scope="module")
def components_verdicts():
    return _components_verdicts()


def test_components_plan_or_refuse_every_case(components_verdicts):
    assert len(components_verdicts) == COUNT
    # the generator really exercises both outcomes
    assert 0.3 * COUNT < components_verdicts.count("planned") < 0.9 * COUNT


def test_planner_fmu_gives_the_same_verdicts(fmu_paths, components_verdicts):
    out = subprocess.run([sys.executable, str(HERE / "planner_fmu_fuzz.py"), str(fmu_paths["DeltaPlanner"]),
                          str(SEED), str(COUNT)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    lines = [json.loads(s[7:]) for s in out.stdout.splitlines() if s.startswith("RESULT ")]
    assert len(lines) == 1, out.stdout[-2000:]
    report = lines[0]
    assert report["violations"] == [], report["violations"][:5]
    assert report["verdicts"] == components_verdicts
