"""Cycle time of the paper's star under motor limits: fixed LSPB timing vs uniform slowing vs TOPP-RA.

The star (paper-notes.md: v = 0.08 m/s, a = 1 m/s^2, 10 samples per segment, the
combined method) takes 9.88 s of the paper's 10 s run. Stated limits per joint
(defaults below): 2 rad/s, 20 rad/s^2, 1.2 N*m; the star's holding torque is
0.47-0.84 N*m, so 1.2 N*m leaves about 0.4 N*m for accelerating. Prints how each
figure is measured; then runs the time-optimal star through the co-simulation (three
FMUs, our master, 0.5 ms, the paper's PID) and prints its tracking error and peak
torque; with --plot, draws the joint velocity and acceleration against their limits.
Needs toppra. Run: python benchmarks/time_optimal_star.py [--velocity W]
[--acceleration A] [--torque T] [--payload KG] [--plot docs/img/time_optimal.png]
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
from fmus import FMU_DIR


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--velocity", type=float, default=2.0, help="rad/s per joint")
    ap.add_argument("--acceleration", type=float, default=20.0, help="rad/s^2 per joint")
    ap.add_argument("--torque", type=float, default=1.2, help="N*m per joint")
    ap.add_argument("--payload", type=float, default=0.0, help="kg")
    ap.add_argument("--plot", help="PNG file for the velocity and acceleration profiles against their limits")
    ap.add_argument("--fmu-dir", default=FMU_DIR)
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
    cosimulate(args, cycle)
    if args.plot:
        plot(args, plan, t, omega, alpha)


def cosimulate(args, cycle):
    """The time-optimal star through the co-simulation: the planner FMU plans it itself."""
    from fmus.build import ensure_fmus
    from orchestrator.cosim.master import run
    from orchestrator.outputs.metrics import compute_metrics
    from orchestrator.system.load import load_scenario

    limits = {f"{name}[{j}]": value for name, value in (("max_velocity", args.velocity),
                                                        ("max_acceleration", args.acceleration),
                                                        ("max_torque", args.torque)) for j in (1, 2, 3)}
    for feedforward in ("hold", "inverse_dynamics"):
        scenario = load_scenario().with_parameters("planner", timing="time_optimal", feedforward=feedforward,
                                                   **limits).with_parameters("plant", payload=args.payload)
        scenario = scenario.with_parameters("planner", payload=args.payload).with_times(stop_time=3.0)
        res = run(scenario, ensure_fmus(args.fmu_dir))
        m = compute_metrics(res, scenario.metrics)
        f = lambda v, s=1.0: " / ".join(f"{x * s:.3g}" for x in v)  # noqa: E731
        print(f"[co-simulation, feedforward {feedforward}] 3 s at 0.5 ms, plan {m['plan_duration_s']:.4f} s "
              f"(the FMU's own plan; {cycle:.4f} s here): peak tracking error {f(m['peak_tracking_error_rad'], 1e3)}"
              f" mrad, peak torque {f(m['peak_torque_Nm'])} N*m, peak torque rate "
              f"{f(m['peak_torque_rate_Nm_per_s'])} N*m/s")


def plot(args, plan, t, omega, alpha):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for ax, data, limit, label in ((axes[0], omega, args.velocity, "omega [rad/s]"),
                                   (axes[1], alpha, args.acceleration, "alpha [rad/s^2]")):
        for j in range(3):
            ax.plot(t, data[:, j], lw=0.8, label=f"joint {j + 1}")
        for sign in (1, -1):
            ax.axhline(sign * limit, color="k", lw=0.8, ls="--")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncol=3)
    axes[0].set_title(f"Time-optimal star: {plan.t_end - plan.t_start:.3f} s (limits dashed; torque "
                      f"{args.torque} N*m)")
    axes[-1].set_xlabel("t [s]")
    fig.savefig(args.plot, dpi=110, bbox_inches="tight")
    print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
    sys.stdout.flush()
