"""Where smoothness pays: the paper's comparison (Cartesian-only against combined planning) on the plant with
elastic joints, across joint stiffness.

For each first natural frequency f1 in 5, 10, 20, 50 and 100 Hz (locked rotor, at the star's first point:
components.elastic.natural_frequency), the stiffness k that gives it (components.elastic.stiffness_for, the same on
every joint), a damping ratio of 2 % (c = 2 * 0.02 * sqrt(k J), J = 0.023 kg*m^2, the arm's inertia there) and
the default motor inertia (1e-2 kg*m^2), the star (orchestrator/scenarios/star_elastic.toml: the paper's PID on the
motor encoder) in both modes, run to the plan's end + 0.5 s, as ``orchestrator.run`` runs it. Measured at the arm:

- the peak and rms tracking error (max over the joints, mrad);
- the residual vibration: the peak |theta - theta_ref| in the 0.5 s after the plan ends, while the planner holds
  the last point (mrad), and its ringing: the peak |error - its mean| there (the residual less the arms' static
  sag, tau_hold / k, which a PID on the motor encoder cannot see);
- the peak torque (N*m) and peak torque rate (N*m/s);
- and which runs diverge (reported as such).

Prints the table and the combined method's reduction of each, 100 (cartesian - combined) / cartesian, and with
--plot draws the reductions against f1 with the paper's 10-44 % drawn in. With --tune N, also the gains
``delta-cosim tune`` finds at each stiffness (N trials, 2 workers, over the first 2 s of the combined star,
seed 1; shared gains) and the same comparison with them. docs/results.md ("Where smoothness pays") quotes its
output.

Run: python benchmarks/elastic_study.py [--plot docs/img/elastic_reduction.png] [--tune 16]
"""
import argparse
import math
import time

import numpy as np

import orchestrator
from components.elastic_analysis import stiffness_for
from components.kinematics import inverse_kinematics
from components.planner import PlannerSettings
from orchestrator.common.process import leave

FREQUENCIES = (5.0, 10.0, 20.0, 50.0, 100.0)
MODES = ("cartesian", "combined")
ZETA, ARM_INERTIA = 0.02, 0.023
PAPER = (10.53, 44.44)     #: the paper's range of peak-error reductions, %
SETTLE = 0.5               #: s after the plan's end


def _drive(f1):
    """{parameter: value} of the plant at ``f1`` Hz, and its stiffness (N*m/rad)."""
    settings = PlannerSettings()
    first = inverse_kinematics(settings.robot, settings.waypoint_array()[0])
    k = stiffness_for(settings.robot, f1, first)
    c = 2 * ZETA * math.sqrt(k * ARM_INERTIA)
    return {f"{n}[{i}]": v for n, v in (("joint_stiffness", k), ("joint_damping", c)) for i in (1, 2, 3)}, k


def _tuned(f1, trials, folder):
    """The gains ``orchestrator.tune`` finds on the elastic star at ``f1`` ({element: value}), or None."""
    from pathlib import Path

    from orchestrator.system.scenario import SCENARIO_DIR

    values, _ = _drive(f1)
    path = Path(folder) / f"star_elastic_{f1:g}Hz.toml"
    path.write_text((SCENARIO_DIR / "star_elastic.toml").read_text() + "\n[fmus.plant.parameters]\n"
                    + "".join(f'"{k}" = {v!r}\n' for k, v in values.items()))
    r = orchestrator.tune(path, trials=trials, workers=2, stop_time=2.0, seed=1)
    return None if r.best is None else r.best.gains


def _one(scenario, f1, mode, plan, gains=None):
    values, k = _drive(f1)
    c = values["joint_damping[1]"]
    s = scenario.with_parameters("plant", **values).with_parameters("planner", mode=mode)
    if gains:
        s = s.with_parameters("controller", **gains)
    try:
        r = orchestrator.run(s)
    except orchestrator.CosimError as exc:
        return {"f1": f1, "mode": mode, "k": k, "diverged": str(exc).splitlines()[0]}
    m, t = r.metrics, r.time
    signed = r.vector("planner.theta_ref") - r.vector("plant.theta")
    error = np.abs(signed)
    after = t > plan + 1e-9
    settle = signed[after]
    ringing = float(np.max(np.abs(settle - np.mean(settle, axis=0)))) * 1e3
    return {"f1": f1, "mode": mode, "k": k, "c": c, "diverged": None,
            "peak": max(m["peak_tracking_error_rad"]) * 1e3, "rms": max(m["rms_tracking_error_rad"]) * 1e3,
            "residual": float(np.max(error[after])) * 1e3, "ringing": ringing, "torque": max(m["peak_torque_Nm"]),
            "rate": max(m["peak_torque_rate_Nm_per_s"]), "wall": m["wall_time_s"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plot", help="write the reductions' figure here (PNG)")
    ap.add_argument("--tune", type=int, default=0, metavar="N", help="also tune the PID at each stiffness, N trials")
    args = ap.parse_args()
    base = orchestrator.load_scenario("star_elastic")
    plan = PlannerSettings().plan_with_report(0.0)[1].plan_duration_s      # s, the star's motion
    stop = math.ceil((plan + SETTLE) / base.step_size) * base.step_size
    scenario = base.with_times(stop_time=stop)
    print(f"the star on DeltaPlantElastic (motor encoder, the paper's PID), to {stop:.4g} s = the plan's end "
          f"{plan:.4g} s + {SETTLE} s; damping ratio {ZETA:.0%}, motor inertia 1e-2 kg*m^2")
    rows, t0 = [], time.perf_counter()
    for f1 in FREQUENCIES:
        for mode in MODES:
            rows.append(_one(scenario, f1, mode, plan))
            r = rows[-1]
            what = r["diverged"] or (f"peak {r['peak']:.3f} mrad, rms {r['rms']:.3f}, residual vibration "
                                     f"{r['residual']:.4f} mrad (ringing {r['ringing']:.4f}), peak torque {r['torque']:.3f} N*m, rate "
                                     f"{r['rate']:.1f} N*m/s ({r['wall']:.1f} s)")
            print(f"f1 {f1:5.1f} Hz (k {r['k']:8.1f} N*m/rad) {mode:9s}: {what}", flush=True)
    print(f"\n{'f1 [Hz]':>8s} {'k [N*m/rad]':>12s} {'peak: cart / comb [mrad]':>26s} {'red.':>7s} "
          f"{'residual: cart / comb [mrad]':>30s} {'red.':>7s} {'rate: cart / comb [N*m/s]':>27s}")
    reductions = []
    for f1 in FREQUENCIES:
        cart, comb = (next(r for r in rows if r["f1"] == f1 and r["mode"] == m) for m in MODES)
        if cart["diverged"] or comb["diverged"]:
            print(f"{f1:8.1f} {cart['k']:12.1f}  diverged: " + "; ".join(f"{r['mode']}: {r['diverged']}"
                                                                     for r in (cart, comb) if r["diverged"]))
            reductions.append((f1, math.nan, math.nan, math.nan, math.nan))
            continue
        red = lambda key: 100 * (cart[key] - comb[key]) / cart[key]  # noqa: E731
        reductions.append((f1, red("peak"), red("residual"), red("ringing"), red("rate")))
        print(f"{f1:8.1f} {cart['k']:12.1f} {cart['peak']:12.3f} / {comb['peak']:<11.3f} {red('peak'):6.1f}% "
              f"{cart['residual']:14.4f} / {comb['residual']:<13.4f} {red('residual'):6.1f}% "
              f"{cart['rate']:12.1f} / {comb['rate']:<12.1f} ringing {cart['ringing']:.4f} / {comb['ringing']:.4f} "
              f"({red('ringing'):.1f}%)")
    print(f"(the paper: peak-error reductions of {PAPER[0]}-{PAPER[1]} %; {time.perf_counter() - t0:.0f} s in all)")
    if args.plot:
        _plot(reductions, args.plot)
        print(f"figure: {args.plot}")
    if args.tune:
        _tuned_table(scenario, plan, args.tune)


def _tuned_table(scenario, plan, trials):
    import tempfile

    print(f"\nwith the gains delta-cosim tune finds at each stiffness ({trials} trials over 2 s, seed 1):")
    with tempfile.TemporaryDirectory() as folder:
        for f1 in FREQUENCIES:
            gains = _tuned(f1, trials, folder)
            if gains is None:
                print(f"f1 {f1:5.1f} Hz: no feasible trial")
                continue
            cart, comb = (_one(scenario, f1, m, plan, gains) for m in MODES)
            shown = ", ".join(f"{k} {v:.4g}" for k, v in gains.items() if k.endswith("[1]"))
            if cart["diverged"] or comb["diverged"]:
                print(f"f1 {f1:5.1f} Hz ({shown}): diverged: {cart['diverged'] or comb['diverged']}")
                continue
            red = lambda key: 100 * (cart[key] - comb[key]) / cart[key]  # noqa: E731
            print(f"f1 {f1:5.1f} Hz ({shown}): peak {cart['peak']:.3f} / {comb['peak']:.3f} mrad ({red('peak'):.1f}%), "
                  f"ringing {cart['ringing']:.4f} / {comb['ringing']:.4f} mrad ({red('ringing'):.1f}%), torque rate "
                  f"{cart['rate']:.1f} / {comb['rate']:.1f} N*m/s ({red('rate'):.1f}%)", flush=True)


def _plot(reductions, path):
    import matplotlib
    matplotlib.use("Agg")
    from orchestrator.outputs.plots import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.0, 4.2))
    f = [r[0] for r in reductions]
    ax.axhspan(*PAPER, color="tab:green", alpha=0.15, label="the paper's peak-error reductions (10.5-44.4 %)")
    ax.plot(f, [r[1] for r in reductions], "o-", label="peak tracking error")
    ax.plot(f, [r[2] for r in reductions], "s--", label="residual error (0.5 s after the plan)")
    ax.plot(f, [r[3] for r in reductions], "^:", label="its ringing (less the static sag)")
    ax.plot(f, [r[4] for r in reductions], "d-", color="tab:purple", label="peak torque rate")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xscale("log")
    ax.set_xticks(f, [f"{v:g}" for v in f])
    ax.set_xlabel("first natural frequency f1 of the elastic joints [Hz] (locked rotor)")
    ax.set_ylabel("combined against Cartesian-only: reduction [%]")
    ax.set_title("Where smoothness pays: DeltaPlantElastic, the paper's PID on the motor encoder")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    save_figure(fig, path)


if __name__ == "__main__":
    main()
    leave(0)
