"""Recovery of plant parameters from a log the estimator did not make: ``delta-cosim identify`` with the Python
DeltaPlant on a log made by the C plant (DeltaPlantNative).

The logs: the time-optimal star (star_time_optimal.toml, 3 s) and, for validation, the paper's star (10 s),
each run by ``delta-cosim run --plant DeltaPlantNative`` with the plant's payload, m_b, friction_viscous[1..3] and
friction_coulomb[1..3] set to TRUTH, then seeded Gaussian noise added: sigma 1e-5 rad on the angles, 1e-3 N*m
on the torques (each seed of --seeds). The fit:

    delta-cosim identify LOG.csv star_time_optimal --estimate payload=0:1 m_b=0.1:1 friction_viscous=0:0.1
        friction_coulomb=0:0.1 --validate STAR.csv --validate-scenario star --workers 2

Prints each value's truth, estimate, relative error, standard error and whether the truth lies in its 95 % and
99 % intervals; the fit's and the validation's NRMSE per signal, and the validation's NRMSE floor that the noise
alone sets (sigma / the logged signal's standard deviation); the correlation warnings, the evaluations and the
wall time. docs/identification.md quotes its output.

Run: python benchmarks/identify_recovery.py [--seeds 1,2,3,4,5] [--out out/identify_recovery]
"""
import argparse
import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from orchestrator.system.scenario import SCENARIO_DIR

TRUTH = {"payload": 0.25, "m_b": 0.40, "friction_viscous[1]": 0.020, "friction_viscous[2]": 0.030,
         "friction_viscous[3]": 0.025, "friction_coulomb[1]": 0.015, "friction_coulomb[2]": 0.020,
         "friction_coulomb[3]": 0.010}
"""The plant that made the logs (SI: kg, N*m*s/rad, N*m); the defaults are 0, 0.3392, 0 and 0."""
NOISE = {"plant.theta": 1e-5, "controller.tau": 1e-3}
ESTIMATE = ["payload=0:1", "m_b=0.1:1", "friction_viscous=0:0.1", "friction_coulomb=0:0.1"]


def _cli(*args) -> str:
    done = subprocess.run([sys.executable, "-m", "orchestrator.cli", *map(str, args)], capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"delta-cosim {' '.join(map(str, args))} failed:\n{done.stderr[-3000:]}")
    return done.stdout


def _truth_scenario(name: str, folder: Path) -> Path:
    lines = ["", "[fmus.plant.parameters]"] + [f'"{k}" = {v!r}' for k, v in TRUTH.items()]
    path = folder / f"{name}_truth.toml"
    path.write_text((SCENARIO_DIR / f"{name}.toml").read_text() + "\n".join(lines) + "\n")
    return path


def _noisy(clean: Path, noisy: Path, seed: int) -> None:
    rng = np.random.default_rng(seed)
    with open(clean, newline="") as fh:
        rows = list(csv.reader(fh))
    head = rows[0]
    sigma = [next((s for p, s in NOISE.items() if n.startswith(p + "[")), 0.0) for n in head]
    with open(noisy, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(head)
        for row in rows[1:]:
            w.writerow([c if s == 0.0 else repr(float(c) + rng.normal(0.0, s)) for c, s in zip(row, sigma)])


def _logs(folder: Path, seed: int) -> tuple:
    out = []
    for name in ("star_time_optimal", "star"):
        run = folder / f"{name}_run"
        if not (run / "results.csv").is_file():
            _cli("run", _truth_scenario(name, folder), "--plant", "DeltaPlantNative", "--out", run)
        _noisy(run / "results.csv", folder / f"{name}_seed{seed}.csv", seed)
        out.append(folder / f"{name}_seed{seed}.csv")
    return tuple(out)


def _floor(log: Path) -> dict:
    """sigma / std of each noisy signal of ``log``: the NRMSE that the noise alone gives a perfect model."""
    with open(log, newline="") as fh:
        rows = list(csv.reader(fh))
    data = np.array(rows[1:], float)
    out = {}
    for j, n in enumerate(rows[0]):
        s = next((s for p, s in NOISE.items() if n.startswith(p + "[")), 0.0)
        if s:
            out[n] = s / float(np.std(data[:, j]))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1", help="noise seeds, comma-separated (default 1)")
    ap.add_argument("--out", default="out/identify_recovery")
    args = ap.parse_args()
    folder = Path(args.out)
    folder.mkdir(parents=True, exist_ok=True)
    in95 = in99 = total = 0
    for seed in (int(s) for s in args.seeds.split(",")):
        fit_log, star_log = _logs(folder, seed)
        out = folder / f"fit_seed{seed}"
        t0 = time.perf_counter()
        _cli("identify", fit_log, "star_time_optimal", "--estimate", *ESTIMATE, "--validate", star_log,
             "--validate-scenario", "star", "--workers", 2, "--out", out)
        wall = time.perf_counter() - t0
        data = json.loads((out / "identify.json").read_text())
        print(f"seed {seed}: {data['evaluations']} co-simulations, {data['passes']} pass(es), {wall:.1f} s "
              f"(the command); noise estimated {data['noise']}")
        print(f"  {'parameter':22s}{'truth':>10s}{'estimate':>13s}{'rel. error':>12s}{'stderr':>11s}  in 95 %  in 99 %")
        for name, truth in TRUTH.items():
            e = data["estimates"][name]
            a95 = e["ci95"][0] <= truth <= e["ci95"][1]
            a99 = e["ci99"][0] <= truth <= e["ci99"][1]
            in95, in99, total = in95 + a95, in99 + a99, total + 1
            print(f"  {name:22s}{truth:10.4g}{e['estimate']:13.6g}{(e['estimate'] - truth) / truth:12.2e}"
                  f"{e['stderr']:11.2e}  {'yes' if a95 else 'NO':>7s}  {'yes' if a99 else 'NO':>7s}")
        print(f"  fit NRMSE max {data['fit']['nrmse_max']:.4g}; validation (the star) NRMSE "
              + ", ".join(f"{k} {v:.4g}" for k, v in data["validation"]["nrmse"].items()))
        floor = _floor(star_log)
        print(f"  validation NRMSE max {data['validation']['nrmse_max']:.4g}; the noise alone gives "
              + ", ".join(f"{k} {v:.4g}" for k, v in floor.items()))
        for w in data["correlation"]["warnings"]:
            print(f"  warning: {w}")
    print(f"in all: truth inside the 95 % interval {in95} of {total}, inside the 99 % interval {in99} of {total}")


if __name__ == "__main__":
    main()
