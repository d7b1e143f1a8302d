"""Cycle time of the paper's star under motor limits: fixed LSPB timing vs uniform slowing vs TOPP-RA.

The star (paper-notes.md: v = 0.08 m/s, a = 1 m/s^2, 10 samples per segment, the
combined method) takes 9.88 s of the paper's 10 s run. Stated limits per joint
(defaults below): 2 rad/s, 20 rad/s^2, 1.2 N*m; the star's holding torque is
0.47-0.84 N*m, so 1.2 N*m leaves about 0.4 N*m for accelerating. Prints how each
figure is measured. Needs toppra. Run: python benchmarks/time_optimal_star.py
[--velocity W] [--acceleration A] [--torque T] [--payload KG]
"""
import argparse
import sys
import time

import numpy as np

from components import batch
from components.cartesian import CartesianPlan, star_waypoints
from components.joint_spline import JointPlan
from components.limits import JointLimits, measure_peaks, scale_to_limits, time_scaled
from components.parameters import RobotParameters
from components.time_optimal import time_optimal_plan


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--velocity", type=float, default=2.0, help="rad/s per joint")
    ap.add_argument("--acceleration", type=float, default=20.0, help="rad/s^2 per joint")
    ap.add_argument("--torque", type=float, default=1.2, help="N*m per joint")
    ap.add_argument("--payload", type=float, default=0.0, help="kg")
    args = ap.parse_args()
    params = RobotParameters(payload=args.payload)
    limits = JointLimits(args.velocity, args.acceleration, max_torque=args.torque)
    cart = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
    joint = JointPlan.from_cartesian(params, cart, 10)
    print(f"limits per joint: {args.velocity} rad/s, {args.acceleration} rad/s^2, {args.torque} N*m; "
          f"payload {args.payload} kg")
    peaks = measure_peaks(params, joint)
    print(f"[fixed] paper's timing: cycle {joint.t_end - joint.t_start:.3f} s; peaks (0.5 ms samples) "
          f"|omega| {peaks.values('velocity').max():.3f} rad/s, |alpha| {peaks.values('acceleration').max():.2f} "
          f"rad/s^2, |tau| {peaks.values('torque').max():.3f} N*m")

    # the fastest uniform time scaling of the fixed plan: speed it up by 1/k' until a limit binds
    fast = time_scaled(joint, 0.1)
    scaled = scale_to_limits(params, fast, limits)
    print(f"[uniform] the fixed plan sped up uniformly until a limit binds: cycle "
          f"{scaled.plan.t_end - scaled.plan.t_start:.3f} s (scale_to_limits on the plan sped up 10x)")

    t0 = time.perf_counter()
    plan = time_optimal_plan(params, joint, limits, segment_starts=cart.starts)
    build = time.perf_counter() - t0
    cycle = plan.t_end - plan.t_start
    print(f"[time_optimal] TOPP-RA: cycle {cycle:.4f} s ({9.88 / cycle:.2f}x faster than the fixed 9.88 s), "
          f"{len(plan.grid)} grid points, {plan.solves} solves, built in {build:.2f} s (wall)")
    t = plan.t_start + 5e-4 * np.arange(int(cycle / 5e-4) + 1)
    theta, omega, alpha = plan.sample(t)
    tau = batch.inverse_dynamics(params, theta, omega, alpha)
    ratios = np.hstack([np.abs(omega) / args.velocity, np.abs(alpha) / args.acceleration, np.abs(tau) / args.torque])
    close = ratios.max(axis=1)
    print(f"    active limits on the 0.5 ms samples: {100 * np.mean(close >= 0.95):.1f} % within 5 % of a limit, "
          f"{100 * np.mean(close >= 0.99):.1f} % within 1 %; largest ratio {ratios.max():.6f}")
    print("    limits of the last solve (tightened for the overshoot between grid points):")
    for q in ("velocity", "acceleration", "torque"):
        asked, used = np.array(limits.of(q)), np.array(plan.solved_limits.of(q))
        print(f"      {q:<12} " + ", ".join(f"{100 * (1 - u / a):.3f} %" if np.isfinite(a) else "no limit"
                                         for u, a in zip(used, asked)))
    pk = measure_peaks(params, plan)
    print(f"    jerk (finite difference of alpha over 0.5 ms, impulsive at grid points): "
          f"{pk.values('jerk').max():.3g} rad/s^3 (the fixed plan: {peaks.values('jerk').max():.3g})")
    n = 20000
    times = plan.t_start + cycle * np.arange(n) / n
    t0 = time.perf_counter()
    for x in times:
        plan.evaluate(x)
    per_call = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for x in np.linspace(joint.t_start, joint.t_end, n):
        joint.evaluate(x)
    per_joint = (time.perf_counter() - t0) / n
    print(f"    evaluate(t): {per_call * 1e6:.2f} us per call over {n} calls (JointPlan.evaluate: "
          f"{per_joint * 1e6:.2f} us), wall clock on this machine")


if __name__ == "__main__":
    main()
    sys.stdout.flush()
