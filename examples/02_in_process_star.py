"""The paper's experiment in-process (no FMI): both planning methods under the same PID.

Run: python examples/02_in_process_star.py [stop_time_s]
"""
import sys

import numpy as np

from components.cartesian import CartesianPlan, star_waypoints
from components.closed_loop import Reference, simulate
from components.joint_spline import JointPlan
from components.parameters import RobotParameters
from components.pid import PIDGains


def main(stop_time: float = 10.0):
    robot = RobotParameters()
    plan = CartesianPlan.plan(star_waypoints(), speed=0.08, accel=1.0)     # m/s, m/s^2
    spline = JointPlan.from_cartesian(robot, plan, samples_per_segment=10, ends="rest")
    rates = {}
    for mode in ("cartesian", "combined"):
        out = simulate(robot, Reference(robot, plan, spline, mode), PIDGains(), stop_time)
        error = np.max(np.abs(out["theta_ref"] - out["theta"]), axis=0)
        rates[mode] = np.max(np.abs(np.diff(out["tau"], axis=0)), axis=0) / PIDGains().sample_time
        print(f"{mode:>9}: peak error {np.round(error * 1e3, 3)} mrad, peak torque rate "
              f"{np.round(rates[mode], 1)} N*m/s")
    return rates


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 10.0)
