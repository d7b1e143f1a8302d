"""The MuJoCo multibody plant against the lumped model: cost per step and torque differences.

Prints
- the wall time of one 1 ms communication step of the multibody model (10 RK4 steps of
  0.1 ms), at rest and along the star in closed loop, and through DeltaMultibody.fmu
  (set 3 inputs, doStep, get 6 outputs) when --fmu PATH is given;
- the holding torque of the multibody model against the paper's and the uniform-rod lumping
  at five poses;
- the peak torque difference along the paper's star (combined mode): inverse dynamics of the
  reference under both lumpings and the multibody model's rigid inverse dynamics, and the
  closed loop (PID at 1 ms) on the lumped and on the multibody plant.
Run: python benchmarks/multibody.py [--stop-time S] [--fmu build/fmus/DeltaMultibody.fmu]
"""
import argparse
import time

import numpy as np

from components.cartesian import CartesianPlan, star_waypoints
from components.closed_loop import Reference, simulate
from components.dynamics import holding_torque, inverse_dynamics
from components.joint_spline import JointPlan
from components.kinematics import inverse_kinematics
from components.parameters import RobotParameters
from components.pid import PIDGains, PIDState, pid_step
from fmus.sources.delta_multibody_model import DeltaMultibodyModel

P = RobotParameters()
PU = RobotParameters(passive_link_split="uniform_rod")
POSES = [(0.0, 0.0, -0.45), (0.1, 0.0, -0.42), (-0.05, 0.1, -0.55), (0.08, -0.08, -0.6), (0.0, 0.12, -0.38)]
H = 1e-3


def holding(model):
    print("holding torque (N*m): multibody vs lumped")
    for p in POSES:
        theta = inverse_kinematics(P, p)
        tau = model.rigid_inverse_dynamics(theta, np.zeros(3), np.zeros(3))
        d_paper = holding_torque(P, theta) - tau
        d_unif = holding_torque(PU, theta) - tau
        rel = np.max(np.abs(d_paper) / np.abs(tau))
        print(f"  p = {p} m: multibody {np.round(tau, 4)}, paper - multibody {np.round(d_paper, 4)} "
              f"(max {np.max(np.abs(d_paper)):.4f}, {100 * rel:.1f} %), uniform_rod - multibody "
              f"{np.max(np.abs(d_unif)):.1e}")


def step_cost(model, steps=1000):
    theta = inverse_kinematics(P, POSES[0])
    model.assemble(theta)
    tau = holding_torque(PU, theta)
    t0 = time.perf_counter()
    for _ in range(steps):
        model.step(tau, H)
    return (time.perf_counter() - t0) / steps


def fmu_cost(path, steps=1000):
    from orchestrator.fmi.fmi2_cs import Fmi2CoSimulation as Fmu

    theta = inverse_kinematics(P, POSES[0])
    tau = list(holding_torque(PU, theta) * 1e3)
    with Fmu(path, "bench") as fmu:
        fmu.instantiate(0.0)
        fmu.exit_initialization()
        ins = fmu.refs([f"motor_torque_{i}" for i in (1, 2, 3)])
        outs = fmu.refs([f"Joint_{i}.{q}" for q in ("phi", "phi_dot") for i in (1, 2, 3)])
        t0 = time.perf_counter()
        for k in range(steps):
            fmu.set_reals(ins, tau)
            fmu.do_step(k * H, H)
            fmu.get_reals(outs)
        return (time.perf_counter() - t0) / steps


def star(model, stop_time):
    plan = CartesianPlan.plan(star_waypoints(), 0.08, 1.0)
    ref = Reference(P, plan, JointPlan.from_cartesian(P, plan, 10), "combined", "hold")
    # inverse dynamics of the reference every 10 ms
    rows = []
    for t in np.arange(0.0, stop_time + 1e-9, 0.01):
        r = ref(t)
        rows.append((inverse_dynamics(P, r.theta, r.omega, r.alpha), inverse_dynamics(PU, r.theta, r.omega, r.alpha),
                     model.rigid_inverse_dynamics(r.theta, r.omega, r.alpha)))
    paper, unif, multi = (np.array(x) for x in zip(*rows))
    print(f"star inverse dynamics ({stop_time:g} s, every 10 ms), N*m per joint:")
    print(f"  peak |tau| multibody {np.round(np.max(np.abs(multi), 0), 4)}, "
          f"paper {np.round(np.max(np.abs(paper), 0), 4)}")
    print(f"  peak |paper - multibody|       {np.round(np.max(np.abs(paper - multi), 0), 4)}")
    print(f"  peak |uniform_rod - multibody| {np.round(np.max(np.abs(unif - multi), 0), 4)}")
    # closed loop, PID at 1 ms, plant stepped every 1 ms with the torque held
    gains = PIDGains(sample_time=H)
    n = int(round(stop_time / H))
    model.assemble(ref(0.0).theta)
    state, theta, tau_mb, closure, turn = PIDState(), [], [], 0.0, 0.0
    t0 = time.perf_counter()
    for k in range(n + 1):
        r = ref(k * H)
        tau, nxt = pid_step(gains, state, r.theta - model.theta, r.tau_ff)
        theta.append(model.theta)
        tau_mb.append(tau)
        if k < n:
            state = nxt
            model.step(tau, H)
            closure, turn = max(closure, model.closure_error), max(turn, model.platform_rotation)
    wall = (time.perf_counter() - t0) / n
    theta, tau_mb = np.array(theta), np.array(tau_mb)
    lumped = simulate(P, ref, gains, stop_time)
    lumped_u = simulate(PU, ref, gains, stop_time)
    err = lambda th: np.max(np.abs(lumped["theta_ref"] - th), 0)  # noqa: E731
    print(f"star closed loop ({stop_time:g} s, PID at 1 ms): {wall * 1e6:.0f} us per step (PID + reference + plant)")
    print(f"  peak tracking error (rad) multibody {np.round(err(theta), 5)}, lumped paper "
          f"{np.round(err(lumped['theta']), 5)}, lumped uniform_rod {np.round(err(lumped_u['theta']), 5)}")
    print(f"  peak |tau| multibody {np.round(np.max(np.abs(tau_mb), 0), 4)}, lumped paper "
          f"{np.round(np.max(np.abs(lumped['tau']), 0), 4)}")
    print(f"  peak |tau_multibody - tau_lumped_paper| {np.round(np.max(np.abs(tau_mb - lumped['tau']), 0), 4)}, "
          f"uniform_rod {np.round(np.max(np.abs(tau_mb - lumped_u['tau']), 0), 4)}")
    print(f"  closure violation max {closure:.2e} m, platform rotation max {turn:.2e} rad, "
          f"MuJoCo warnings {model.warnings() or 'none'}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--stop-time", type=float, default=10.0)
    ap.add_argument("--fmu", default=None, help="path of a built DeltaMultibody.fmu to time through fmpy")
    args = ap.parse_args()
    model = DeltaMultibodyModel(P)
    print(f"model: nq {model.model.nq}, nv {model.model.nv}, {model.model.neq} connect constraints, "
          f"timestep {model.options.timestep} s, {model.options.integrator}, solref {model.options.solref}, "
          f"solimp {model.options.solimp}")
    print(f"one 1 ms step at rest: {step_cost(model) * 1e6:.0f} us")
    if args.fmu:
        print(f"one 1 ms step through the FMU (set, doStep, get): {fmu_cost(args.fmu) * 1e6:.0f} us")
    holding(model)
    star(model, args.stop_time)


if __name__ == "__main__":
    main()
