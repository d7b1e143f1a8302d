"""The same experiment as a co-simulation of three FMUs, driven from Python.

Builds the FMUs (if needed) into build/fmus, runs the default scenario with fmpy
and prints the tracking error. Run: python examples/03_cosimulation.py [stop_time_s]
"""
import sys

import numpy as np

from fmus.build import ensure_fmus
from orchestrator.cosim.master import run
from orchestrator.common.process import leave
from orchestrator.system.load import load_scenario


def main(stop_time: float = 10.0, fmu_dir="build/fmus"):
    scenario = load_scenario().with_times(stop_time=stop_time)   # orchestrator/scenarios/star.toml
    results = run(scenario, ensure_fmus(fmu_dir))
    error = results.vector("planner.theta_ref") - results.vector("plant.theta")
    print(f"{len(results.time)} samples in {results.wall_time_s:.2f} s; "
          f"peak tracking error {np.round(np.max(np.abs(error), axis=0) * 1e3, 3)} mrad")
    return results


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 10.0)
    leave(0)   # skip the native teardown of the FMU libraries (README, known limitations)
