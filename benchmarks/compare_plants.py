"""The lumped plant against the multibody plant on the paper's star: both planning modes, three feedforwards.

Runs orchestrator/scenarios/star_multibody.toml (PID and plant at 1 ms, planner at 0.5 ms)
with the plant as it is (DeltaMultibody.fmu, MuJoCo) and with our lumped DeltaPlant at the same
rates, for mode in (cartesian, combined) x feedforward in (hold, gravity, inverse_dynamics),
through the real master. Prints the metrics, the reduction the combined method gives on each
plant (the paper's Tables 2-4 claim), and the peak torque difference between the plants for the
same reference; writes docs/img/plants_error.png (tracking error, combined mode, at the 1 ms points)
and docs/img/plants_torque.png (the torque difference between the plants).
Run: python benchmarks/compare_plants.py [--stop-time S] [--fmu-dir DIR] [--no-plots]
"""
import argparse
import tomllib
from pathlib import Path

import numpy as np

from fmus import FMU_DIR
from fmus.build import ensure_fmus
from orchestrator.cosim.master import run
from orchestrator.outputs.metrics import MetricsObserver
from orchestrator.outputs.plots import pyplot, save_figure
from orchestrator.common.process import leave
from orchestrator.cosim.recording import MemoryObserver
from orchestrator.system.scenario import parse_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "orchestrator" / "scenarios" / "star_multibody.toml"
FEEDFORWARDS = ("hold", "gravity", "inverse_dynamics")


def scenario(plant: str, mode: str, feedforward: str, stop: float):
    data = tomllib.loads(SCENARIO.read_text())
    data["master"]["stop_time"] = stop
    data["fmus"]["planner"]["parameters"].update(mode=mode, feedforward=feedforward)
    if plant == "lumped":
        data["fmus"]["plant"] = {"fmu": "DeltaPlant", "contract": "plant", "step_size": 1e-3}
    return parse_scenario(data, str(SCENARIO), SCENARIO.parent)


def one(paths, plant, mode, feedforward, stop):
    """(metrics, signals at the PID's 1 ms points: time s, tracking error rad, torque N*m)."""
    sc = scenario(plant, mode, feedforward, stop)
    metrics, memory = MetricsObserver(sc.metrics, sc.step_size, mode), MemoryObserver()
    res = run(sc, paths, observers=[metrics, memory])
    time, data = memory.arrays()
    col = lambda name: data[::2, [res.names.index(f"{name}[{j}]") for j in (1, 2, 3)]]  # noqa: E731
    return metrics.result(res.wall_time_s), (time[::2], col("planner.theta_ref") - col("plant.theta"),
                                            col("controller.tau"))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--stop-time", type=float, default=10.0)
    ap.add_argument("--fmu-dir", default=FMU_DIR)
    ap.add_argument("--no-plots", action="store_true")
    args = ap.parse_args()
    paths = ensure_fmus(args.fmu_dir, ("DeltaPlanner", "DeltaController", "DeltaPlant", "DeltaMultibody"))
    results = {}
    for feedforward in FEEDFORWARDS:
        for mode in ("cartesian", "combined"):
            for plant in ("lumped", "multibody"):
                results[plant, mode, feedforward] = one(paths, plant, mode, feedforward, args.stop_time)
    f = lambda v, s=1e3: " / ".join(f"{x * s:.3g}" for x in v)  # noqa: E731
    print(f"star, {args.stop_time:g} s, PID and plant at 1 ms (scenario {SCENARIO.name}); per joint 1 / 2 / 3")
    print(f"{'feedforward':<17}{'mode':<10}{'plant':<10}{'peak error mrad':<27}{'peak torque N*m':<24}"
          f"{'peak torque rate N*m/s'}")
    for (plant, mode, ff), (m, _) in results.items():
        print(f"{ff:<17}{mode:<10}{plant:<10}{f(m['peak_tracking_error_rad']):<27}{f(m['peak_torque_Nm'], 1):<24}"
              f"{f(m['peak_torque_rate_Nm_per_s'], 1)}")
    print("\nreduction by the combined method, % (paper: error 10.53 / 41.18 / 44.44, torque 3.5 / 11.6 / 1.6)")
    for ff in FEEDFORWARDS:
        for plant in ("lumped", "multibody"):
            c, j = results[plant, "cartesian", ff][0], results[plant, "combined", ff][0]
            red = {k: [100 * (a - b) / a for a, b in zip(c[k], j[k])]
                   for k in ("peak_tracking_error_rad", "peak_torque_Nm", "peak_torque_rate_Nm_per_s")}
            print(f"{ff:<17}{plant:<10} error {f(red['peak_tracking_error_rad'], 1)}   torque "
                  f"{f(red['peak_torque_Nm'], 1)}   torque rate {f(red['peak_torque_rate_Nm_per_s'], 1)}")
    print("\npeak |tau_lumped - tau_multibody| for the same reference, N*m (the lumped model's torque error)")
    for ff in FEEDFORWARDS:
        for mode in ("cartesian", "combined"):
            diff = np.max(np.abs(results["lumped", mode, ff][1][2] - results["multibody", mode, ff][1][2]), axis=0)
            print(f"{ff:<17}{mode:<10} {f(diff, 1)}")
    if not args.no_plots:
        plots(results)


def plots(results):
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for (plant, ff), style in ((("lumped", "hold"), "C0-"), (("multibody", "hold"), "C1-"),
                               (("lumped", "inverse_dynamics"), "C2-"), (("multibody", "inverse_dynamics"), "C3-")):
        t, error, _ = results[plant, "combined", ff][1]
        for j, ax in enumerate(axes):
            ax.plot(t, error[:, j] * 1e3, style, lw=0.7, label=f"{plant}, feedforward {ff}")
            ax.set_ylabel(f"joint {j + 1}\nerror [mrad]")
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    axes[0].set_title("Tracking error on the lumped and the multibody plant (combined mode, PID at 1 ms)")
    axes[-1].set_xlabel("t [s]")
    print(f"wrote {save_figure(fig, ROOT / 'docs' / 'img' / 'plants_error.png')}")
    fig, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    for mode, color in (("cartesian", "C0"), ("combined", "C1")):
        t, _, lumped = results["lumped", mode, "hold"][1]
        _, _, multibody = results["multibody", mode, "hold"][1]
        for j, ax in enumerate(axes):
            ax.plot(t, lumped[:, j] - multibody[:, j], color=color, lw=0.7, label=mode)
            ax.set_ylabel(f"joint {j + 1}\n[N*m]")
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title("Torque on the lumped minus on the multibody plant, same reference (feedforward hold)", fontsize=10)
    axes[-1].set_xlabel("t [s]")
    print(f"wrote {save_figure(fig, ROOT / 'docs' / 'img' / 'plants_torque.png')}")


if __name__ == "__main__":
    main()
    leave(0)
