"""Speed of the paper's star (10 s at 0.5 ms, 20,000 steps), every figure side by side in one run.

Prints, on this machine:
- the co-simulation loop of the default path (three pythonfmu FMUs) and with the native plant
  (DeltaPlantNative.fmu, FMI 2.0 co-simulation), as wall time and real-time factor, the best of
  ``--repeat`` runs: bare (nothing recorded), and recording as `delta-cosim run` does (results.csv
  formatted in a second process, the metrics and the plot data on the fly); then the time per step
  in each FMU's calls (a wrapper around the master's calls, orchestrator.timing, which adds a little
  of its own) and in the master itself;
- the whole ``delta-cosim run`` (start-up, build check, run, results, plots) in a fresh process;
- the floor: set + doStep + get on a trivial pythonfmu FMU, through the same wrapper;
- the in-process loop on components/ (no FMI);
- libcosim stepping the same three FMUs (a Jacobi master; its own process), for the same star.
Run: python benchmarks/cosim_speed.py [--repeat N] [--fmu-dir DIR]
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pythonfmu import FmuBuilder  # before any FMU runs here: an FMU puts its own copy of pythonfmu on sys.path

from components.closed_loop import simulate
from components.pid import PIDGains
from components.planner import PlannerSettings
from fmus.build import ensure_fmus
from orchestrator.fmu import Fmu
from orchestrator.master import run
from orchestrator.process import leave
from orchestrator.scenario import load_scenario
from orchestrator.timing import Timer

ROOT = Path(__file__).resolve().parents[1]
STEPS, H = 20000, 5e-4
TRIVIAL = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real
from pythonfmu.enums import Fmi2Initial


class Trivial(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial=Fmi2Initial.calculated))

    def do_step(self, t, h):
        self.y = self.u
        return True
'''


def loop(paths, plant, repeat):
    """(best bare wall s, best recording wall s, per-FMU us/step, master us/step) of the co-simulation loop."""
    from orchestrator.cli import recording_observers

    scenario = load_scenario().with_fmu("plant", str(paths[plant]))
    bare = recording = float("inf")
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            bare = min(bare, run(scenario, paths, observers=[]).wall_time_s)
            observers, _, _ = recording_observers(scenario, Path(tmp) / "results.csv")
            recording = min(recording, run(scenario, paths, observers=observers).wall_time_s)
    timer = Timer()
    res = run(scenario, paths, observers=[], instrument=timer.wrap)
    per_fmu = {k: v / STEPS * 1e6 for k, v in timer.seconds.items()}
    return bare, recording, per_fmu, (res.wall_time_s - sum(timer.seconds.values())) / STEPS * 1e6


def floor(repeat):
    """us per set + doStep + get on a trivial pythonfmu FMU (one input, one output)."""
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "trivial_fmu.py"
        script.write_text(TRIVIAL)
        fmu_path = FmuBuilder.build_FMU(script, dest=tmp)
        sys.modules.pop("trivial_fmu", None)
        with Fmu(fmu_path, "trivial") as fmu:
            fmu.instantiate(0.0)
            fmu.exit_initialization()
            read, write = fmu.real_reader(["y"]), fmu.real_writer(["u"])
            best = float("inf")
            for _ in range(repeat):
                t0 = time.perf_counter()
                for k in range(STEPS):
                    write((1.0,))
                    fmu.do_step(k * H, H)
                    read()
                best = min(best, time.perf_counter() - t0)
    return best / STEPS * 1e6


def in_process(repeat):
    settings = PlannerSettings()
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate(settings.robot, settings.plan(), PIDGains(), STEPS * H)
        best = min(best, time.perf_counter() - t0)
    return best


def whole_cli(fmu_dir):
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", "--out", str(Path(tmp) / "o"),
                              "--fmu-dir", fmu_dir], capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise SystemExit(f"delta-cosim run failed:\n{out.stderr[-2000:]}")
    return wall


def libcosim(paths):
    """(wall s of its whole process, wall s of its stepping loop) or None when libcosimpy is missing."""
    script = ROOT / "tests" / "fmus" / "libcosim_star.py"
    try:
        import libcosimpy  # noqa: F401
    except ImportError:
        return None
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, str(script), str(paths["DeltaPlanner"]), str(paths["DeltaController"]),
                          str(paths["DeltaPlant"]), str(H), str(STEPS * H)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    result = json.loads([s for s in out.stdout.splitlines() if s.startswith("RESULT ")][-1][7:])
    return wall, result["loop_wall_s"], result["peak_tracking_error_rad"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3, help="runs per loop figure; the best is printed")
    ap.add_argument("--fmu-dir", default="build/fmus")
    args = ap.parse_args()
    paths = ensure_fmus(args.fmu_dir, ("DeltaPlanner", "DeltaController", "DeltaPlant", "DeltaPlantNative"))
    simulated = STEPS * H
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"the star: {simulated:g} s at {H * 1e3:g} ms ({STEPS} steps); best of {args.repeat}")
    for label, plant, goal in (("default path (3 pythonfmu FMUs)", "DeltaPlant", 8),
                               ("native plant (DeltaPlantNative.fmu)", "DeltaPlantNative", 20)):
        bare, recording, per_fmu, master = loop(paths, plant, args.repeat)
        print(f"{label:<38} loop {bare:5.2f} s  real-time factor {simulated / bare:5.1f}x (goal >= {goal}x); "
              f"recording as delta-cosim run does: {recording:5.2f} s, {simulated / recording:5.1f}x")
        print("    instrumented: " + ", ".join(f"{k} {v:.1f} us" for k, v in per_fmu.items())
              + f", master {master:.1f} us per step")
    print(f"{'whole delta-cosim run (fresh process)':<38} {whole_cli(args.fmu_dir):5.2f} s (goal <= 3 s)")
    print(f"{'floor: trivial pythonfmu FMU':<38} {floor(args.repeat):5.2f} us per set + doStep + get")
    wall = in_process(args.repeat)
    print(f"{'in-process loop on components/':<38} loop {wall:5.2f} s  real-time factor {simulated / wall:5.1f}x")
    peer = libcosim(paths)
    if peer is None:
        print("libcosim: libcosimpy is not installed")
    else:
        whole, stepping, _ = peer
        print(f"{'libcosim, the same three FMUs':<38} loop {stepping:5.2f} s  real-time factor "
              f"{simulated / stepping:5.1f}x; whole process {whole:.2f} s")


if __name__ == "__main__":
    main()
    leave(0)
