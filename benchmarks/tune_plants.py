"""The same study on each of our plants: DeltaPlant (the star, 0.5 ms), DeltaPlantNative (the star with
--plant DeltaPlantNative) and DeltaMultibody (star_multibody.toml, 1 ms), each as

    delta-cosim tune SCENARIO [--plant P] --trials 40 --workers 2 --stop-time 3 --seed 1 --out OUT/<plant>

then the scenario's own gains and the tuned ones over the whole 10 s run (``delta-cosim run`` and
``delta-cosim run OUT/<plant>/tuned.toml``, as metrics.json has them). Prints per plant: the objective over the
tuned window (peak |error| of any joint, mrad) of trial 0 and of the best, the whole run's peak error of both and
their ratio, both robustness runs of the best, the peak torque rates, and the margins ``analyze`` predicts for
the best gains on our model (sampled gain margin per joint, the coupled loop's largest |pole| without and with
one more step of delay). docs/results.md ("Tuning") quotes its output.

Run: python benchmarks/tune_plants.py [--trials 40] [--out out/tune_plants] [--plants DeltaPlant,...]
"""
import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from orchestrator.system.scenario import SCENARIO_DIR

STUDIES = {"DeltaPlant": ("star", []), "DeltaPlantNative": ("star", ["--plant", "DeltaPlantNative"]),
           "DeltaMultibody": ("star_multibody", [])}


def _cli(*args) -> None:
    done = subprocess.run([sys.executable, "-m", "orchestrator.cli", *map(str, args)], capture_output=True,
                          text=True)
    if done.returncode != 0:
        raise SystemExit(f"delta-cosim {' '.join(map(str, args))} failed:\n{done.stderr[-2000:]}")


def _peak(folder: Path) -> float:
    return max(json.loads((folder / "metrics.json").read_text())["peak_tracking_error_rad"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--stop-time", type=float, default=3.0)
    ap.add_argument("--out", default="out/tune_plants")
    ap.add_argument("--plants", default=",".join(STUDIES))
    args = ap.parse_args()
    for plant in args.plants.split(","):
        scenario, extra = STUDIES[plant]
        out = Path(args.out) / plant
        t0 = time.perf_counter()
        _cli("tune", scenario, *extra, "--trials", args.trials, "--workers", 2, "--stop-time", args.stop_time,
             "--seed", 1, "--out", out)
        wall = time.perf_counter() - t0
        _cli("run", SCENARIO_DIR / f"{scenario}.toml", *extra, "--out", out / "baseline_run")
        _cli("run", out / "tuned.toml", "--out", out / "tuned_run")
        data = json.loads((out / "tune.json").read_text())
        base, best = data["baseline"], data["best"]
        whole_base, whole_best = _peak(out / "baseline_run"), _peak(out / "tuned_run")
        print(f"{plant}: {data['trials']} trials ({data['feasible']} feasible) on {data['workers']} workers in "
              f"{wall:.1f} s ({data['trials_per_minute']:.1f} per minute); trial 0 {base['status']}")
        print(f"  peak |error| over 0-{args.stop_time:g} s: trial 0 {base['objective'] * 1e3:.3f} mrad, best "
              f"(trial {best['trial']}) {best['objective'] * 1e3:.3f} mrad; gains "
              + ", ".join(f"{k} {v:.4g}" for k, v in best["gains"].items() if k.endswith("[1]")))
        print(f"  whole 10 s run: paper gains {whole_base * 1e3:.3f} mrad, tuned {whole_best * 1e3:.3f} mrad: "
              f"1/{whole_base / whole_best:.1f}")
        rob = best["robustness_objectives"]
        print(f"  best's robustness runs: gain x2 {rob['gain'] * 1e3:.3f} mrad, delay {rob['delay'] * 1e3:.3f} mrad "
              f"(limit 3x {best['objective'] * 1e3:.3f}); peak torque rate trial 0 "
              f"{base['peak_torque_rate_Nm_per_s']:.3g}, best {best['peak_torque_rate_Nm_per_s']:.3g} N*m/s")
        for label, t in (("trial 0", base), ("best", best)):
            m = t.get("predicted_margins")
            if m:
                print(f"  predicted ({label}): sampled gain margin {', '.join(f'{g:.2f}' for g in m['sampled_gain_margin'])}; "
                      f"with one more delay {', '.join(f'{g:.2f}' for g in m['delayed_gain_margin'])}; coupled "
                      f"|pole| {m['coupled_pole_radius']:.5f}, delayed {m['coupled_pole_radius_delayed']:.5f}")
        print(f"  trial wall time / its loops (host reused): {data['trial_over_loop_ratio']:.3f}", flush=True)


if __name__ == "__main__":
    main()
