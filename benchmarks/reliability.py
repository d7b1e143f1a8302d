"""The reliability suite's figures (docs/reliability.md), measured on this machine.

Prints:
- the planner fuzz: 1,000 seeded cases through components and through DeltaPlanner.fmu, by kind
  and verdict, and any violation (a NaN, a plan missing a waypoint, an error that names nothing);
- the FMU abuse: per FMU, the cases, the FMI statuses answered, and whether the host lived;
- 100 instantiate/initialise/step/terminate/free cycles per FMU: growth of the current RSS (VmRSS),
  each FMU in a fresh process;
- Ctrl-C at seeded random moments of real runs: how often each outcome happens (--trials);
- exits: the exit status of --exits short runs of delta-cosim (the exit-time heap corruption of
  pythonfmu 0.7 aborted about one run in 15 before the shim).
Run: python benchmarks/reliability.py [--trials N] [--exits N] [--fmu-dir DIR]
"""
import argparse
import collections
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "reliability"))

from fuzz_cases import cases  # noqa: E402
from interrupt_trial import OUTCOMES, trial  # noqa: E402

from components.kinematics import WorkspaceError  # noqa: E402
from components.parameters import ParameterError  # noqa: E402
from components.planner import PlannerSettings  # noqa: E402
from fmus import FMU_DIR  # noqa: E402
from fmus.build import ensure_fmus  # noqa: E402

SEED, COUNT = 20261213, 1000
CYCLES = r"""
import gc, sys
from orchestrator.fmi.fmi2_cs import Fmi2CoSimulation as Fmu
def rss():
    with open("/proc/self/status") as fh:
        return next(int(l.split()[1]) for l in fh if l.startswith("VmRSS:"))
name, path = sys.argv[1], sys.argv[2]
def cycle():
    with Fmu(path, "cycle") as fmu:
        fmu.instantiate(0.0)
        if name == "DeltaPlant":
            for i in (1, 2, 3):
                fmu.set(f"theta0[{i}]", 0.17135)
        fmu.exit_initialization()
        for k in range(10):
            fmu.do_step(k * 5e-4, 5e-4)
for _ in range(10):
    cycle()
gc.collect(); before = rss()
for _ in range(100):
    cycle()
gc.collect()
print("RESULT", rss() - before)
"""


def fuzz(fmu_dir):
    verdicts = collections.Counter()
    for kind, params, needle in cases(SEED, COUNT):
        try:
            PlannerSettings.from_parameters(params).plan()
            verdicts[kind, "planned"] += 1
        except (ParameterError, WorkspaceError):
            verdicts[kind, "refused"] += 1
    out = subprocess.run([sys.executable, str(ROOT / "tests" / "reliability" / "planner_fmu_fuzz.py"),
                          str(Path(fmu_dir) / "DeltaPlanner.fmu"), str(SEED), str(COUNT)],
                         capture_output=True, text=True)
    report = json.loads([s for s in out.stdout.splitlines() if s.startswith("RESULT ")][-1][7:])
    print(f"planner fuzz, {COUNT} seeded cases (seed {SEED}):")
    for kind in ("inside", "near", "outside", "malformed"):
        print(f"    {kind:<10} planned {verdicts[kind, 'planned']:4d}  refused {verdicts[kind, 'refused']:4d}")
    fmu_counts = collections.Counter(report["verdicts"])
    print(f"    through the FMU: {dict(fmu_counts)}; violations {len(report['violations'])}; host exit "
          f"{out.returncode}")


def abuse(fmu_dir):
    print("FMU abuse (NaN, inf, huge values, wrong types, calls out of order), each FMU in its own process:")
    for name in ("DeltaPlanner", "DeltaController", "DeltaPlant"):
        out = subprocess.run([sys.executable, str(ROOT / "tests" / "reliability" / "fmu_abuse.py"),
                              str(Path(fmu_dir) / f"{name}.fmu")], capture_output=True, text=True)
        results = [json.loads(s[7:]) for s in out.stdout.splitlines() if s.startswith("RESULT ")]
        statuses = collections.Counter(c["status"] for r in results for c in r["calls"])
        labels = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal"}
        answered = sum(r["verdict"] == "answered" for r in results)
        print(f"    {name:<16} {len(results)} cases, {answered} answered, host exit {out.returncode}; calls: "
              + ", ".join(f"{labels.get(k, k)} {v}" for k, v in sorted(statuses.items(), key=str)))


def cycles(fmu_dir):
    print("100 instantiate/initialise/10 steps/terminate/free cycles, growth of VmRSS (fresh process each):")
    for name in ("DeltaPlanner", "DeltaController", "DeltaPlant"):
        out = subprocess.run([sys.executable, "-c", CYCLES, name, str(Path(fmu_dir) / f"{name}.fmu")],
                             capture_output=True, text=True)
        grown = int([s for s in out.stdout.splitlines() if s.startswith("RESULT ")][-1].split()[1])
        print(f"    {name:<16} {grown:6d} KiB ({grown / 100:.1f} KiB a cycle)")


def interrupts(fmu_dir, count):
    rng = np.random.default_rng(11)
    seen = collections.Counter()
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(count):
            in_run = i % 3 != 0
            delay = float(rng.uniform(0, 0.35) if in_run else rng.uniform(0.05, 1.2))
            try:
                seen[trial(Path(tmp) / f"t{i}", fmu_dir, delay, in_run=in_run)] += 1
            except AssertionError as exc:
                seen["FAILED: " + str(exc).splitlines()[0][:100]] += 1
    print(f"Ctrl-C at {count} seeded random moments of `delta-cosim run --stop-time 2` "
          f"(a third from the start, two thirds from the first progress line):")
    for outcome in OUTCOMES + tuple(k for k in seen if k not in OUTCOMES):
        print(f"    {outcome:<40} {seen[outcome]}")


def exits(fmu_dir, count):
    statuses = collections.Counter()
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(count):
            out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", "--stop-time", "0.5", "--out",
                                  str(Path(tmp) / "o"), "--fmu-dir", fmu_dir], capture_output=True)
            statuses[out.returncode] += 1
    print(f"exit statuses of {count} runs of `delta-cosim run --stop-time 0.5`, leaving normally: {dict(statuses)}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=60, help="Ctrl-C trials")
    ap.add_argument("--exits", type=int, default=30, help="short runs whose exit status is counted")
    ap.add_argument("--fmu-dir", default=FMU_DIR)
    args = ap.parse_args()
    ensure_fmus(args.fmu_dir)
    fuzz(args.fmu_dir)
    abuse(args.fmu_dir)
    cycles(args.fmu_dir)
    interrupts(args.fmu_dir, args.trials)
    exits(args.fmu_dir, args.exits)


if __name__ == "__main__":
    main()
