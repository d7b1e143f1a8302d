"""The fuzz cases through DeltaPlanner.fmu with fmpy, one instance each; prints a JSON report.

Usage: python planner_fmu_fuzz.py PLANNER.fmu SEED COUNT
A planned case is stepped to every waypoint time and checked like the components' plan; a
refused one must fail fmi2ExitInitializationMode with a log that names the value. A fatal
instance is left allocated (FMI 2.0: no call after fmi2Fatal).
"""
import json
import sys
import traceback

import numpy as np
from fuzz_cases import cases
from planner_check import check_refusal

from components.kinematics import forward_kinematics
from components.planner import PlannerSettings
from orchestrator.fmi.base import FmuError
from orchestrator.fmi.fmi2_cs import Fmi2CoSimulation as Fmu
from orchestrator.common.process import leave

V3 = ["theta_ref[1]", "theta_ref[2]", "theta_ref[3]"]


def one(path, kind, params, needle):
    fmu = Fmu(path, "fuzz")
    with fmu:
        fmu.instantiate(0.0)
        for key, value in params.items():
            fmu.set(key, value)
        try:
            fmu.exit_initialization()
        except FmuError as exc:
            check_refusal(str(exc), kind, needle)
            return "refused"
        assert needle is None, f"malformed case planned: {params}"
        plan = PlannerSettings.from_parameters(params).cartesian_plan()   # the waypoint times
        refs, t = fmu.refs(V3), 0.0
        for i, t_next in enumerate(plan.starts):
            if t_next > t:
                fmu.do_step(t, float(t_next) - t)
                t = float(t_next)
            theta = fmu.get_reals(refs)
            assert np.all(np.isfinite(theta)), (i, theta)
            at = forward_kinematics(PlannerSettings().robot, theta)
            assert np.max(np.abs(at - plan.waypoints[i])) < 1e-9, (i, at, plan.waypoints[i])
        return "planned"


def main(path, seed, count):
    verdicts, violations = [], []
    for i, (kind, params, needle) in enumerate(cases(int(seed), int(count))):
        try:
            verdicts.append(one(path, kind, params, needle))
        except Exception:
            verdicts.append("violation")
            violations.append({"case": i, "params": params, "error": traceback.format_exc(limit=3)})
    print("RESULT " + json.dumps({"verdicts": verdicts, "violations": violations}), flush=True)


if __name__ == "__main__":
    main(*sys.argv[1:])
    leave(0)
