"""The same experiment as a co-simulation of three FMUs, driven from Python.

Builds the FMUs (if needed) into build/fmus, runs the paper's star with fmpy (orchestrator.run) and
prints the tracking error. Run: python examples/03_cosimulation.py [stop_time_s]
"""
import sys

import numpy as np

import orchestrator


def main(stop_time: float = 10.0, fmu_dir="build/fmus"):
    results = orchestrator.run(stop_time=stop_time, fmu_dir=fmu_dir)   # orchestrator/scenarios/star.toml
    error = results.vector("planner.theta_ref") - results.vector("plant.theta")
    print(f"{len(results.time)} samples in {results.wall_time_s:.2f} s; "
          f"peak tracking error {np.round(np.max(np.abs(error), axis=0) * 1e3, 3)} mrad "
          f"(metrics: {np.round(np.array(results.metrics['peak_tracking_error_rad']) * 1e3, 3)} mrad)")
    return results


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 10.0)
