"""Speed of the default experiment (the paper's star, 10 s at 0.5 ms): co-simulation vs in-process.

Prints wall time, real-time factor, time per macro step split by FMU and by the
master itself, and the same experiment run in-process on components/ without FMI.
Run: python benchmarks/cosim_speed.py [--stop-time S]
"""
import argparse
import time

from components.cartesian import CartesianPlan, star_waypoints
from components.closed_loop import Reference, simulate
from components.joint_spline import JointPlan
from components.parameters import RobotParameters
from components.pid import PIDGains
from fmus.build import ensure_fmus
from orchestrator.master import run
from orchestrator.process import leave
from orchestrator.scenario import load_scenario
from orchestrator.timing import Timer


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--stop-time", type=float, default=10.0)
    args = ap.parse_args()
    paths = ensure_fmus()
    for mode in ("combined", "cartesian"):
        scenario = load_scenario().with_parameters("planner", mode=mode).with_times(stop_time=args.stop_time)
        timer = Timer()
        res = run(scenario, paths, instrument=timer.wrap)
        n = scenario.steps
        in_fmus = sum(timer.seconds.values())
        print(f"[{mode}] co-simulation: {n} steps, wall {res.wall_time_s:.2f} s, "
              f"real-time factor {args.stop_time / res.wall_time_s:.2f}")
        for name, secs in timer.seconds.items():
            print(f"    {name:<10} {secs / n * 1e6:7.1f} us/step (FMI calls + the FMU's own work)")
        print(f"    {'master':<10} {(res.wall_time_s - in_fmus) / n * 1e6:7.1f} us/step "
              f"(loop, recording, initialisation)")
        P = RobotParameters()
        plan = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
        t0 = time.perf_counter()
        ref = Reference(P, plan, JointPlan.from_cartesian(P, plan, 10), mode, "hold")
        simulate(P, ref, PIDGains(), args.stop_time)
        wall = time.perf_counter() - t0
        print(f"[{mode}] in-process (components, no FMI): wall {wall:.2f} s, "
              f"real-time factor {args.stop_time / wall:.2f}, {wall / n * 1e6:.1f} us/step")


if __name__ == "__main__":
    main()
    leave(0)  # skip native teardown of the FMU libraries (orchestrator.process)
