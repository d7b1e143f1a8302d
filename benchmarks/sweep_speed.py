"""Speed of a sweep on Dask: N runs on W local workers against the same N runs one after another.

Each run is the paper's star (10 s simulated at 0.5 ms) in its own process, exactly as the sweep runs it
(orchestrator.tools.sweep.run_task: FMU bytes and scenario written to a temporary folder, `python -m
orchestrator.tools.sweep` started and waited for). The grid: planner.mode x 2, planner.speed x 4, plant.payload x 2.

Measured with time.perf_counter, wall clock:
  one after another: the N run_task calls in this process, in run order, no Dask at all;
  on Dask:           orchestrator.tools.sweep.run_sweep, all of it: LocalCluster start, scattering the FMUs,
                     the runs, sweep.csv rewritten after each run, the plot, the cluster's shutdown.
Both start after the FMUs are built and the spec is checked (orchestrator.tools.sweep.prepare, timed apart).
Also the CPU seconds the runs' processes used (getrusage of the children): with the same CPU seconds, a
worse ratio means the machine was busy with other work (its load average at the start of each pass is
printed). --repeat K alternates the passes (seq, dask, dask, seq, ...) and compares the mean wall times.

Run: python benchmarks/sweep_speed.py [--workers 2] [--stop-time 10] [--repeat 2]
"""
import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

from fmus import FMU_DIR
from orchestrator.common.process import leave
from orchestrator.tools.sweep import SweepSpec, prepare, run_sweep, run_task

SPEC = """
stop_time = {stop}
[grid]
"planner.mode" = ["cartesian", "combined"]
"planner.speed" = [0.06, 0.08, 0.10, 0.12]
"plant.payload" = [0.0, 0.2]
"""


def _children_cpu() -> float:
    """CPU seconds (user + system) of the finished child processes: the runs, whichever thread waited for them."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _own_cpu() -> float:
    """CPU seconds of this process: the Dask scheduler and workers (threads here), the csv, the plot."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _timed(work):
    t0, c0, s0 = time.perf_counter(), _children_cpu(), _own_cpu()
    work()
    return time.perf_counter() - t0, _children_cpu() - c0, _own_cpu() - s0


def _sequential(prepared):
    results = [run_task(r.index, doc, prepared.fmus) for r, doc in zip(prepared.runs, prepared.shipped)]
    assert all(r["status"] == "ok" for r in results), [r["status"] for r in results]


def _dask(prepared, out, workers):
    table = run_sweep(prepared, out, workers=workers)
    assert not table.failed, [r["status"] for r in table.failed]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--stop-time", type=float, default=10.0, help="simulated s per run (default 10)")
    ap.add_argument("--repeat", type=int, default=1, help="passes of each kind, alternating (default 1)")
    ap.add_argument("--fmu-dir", default=FMU_DIR)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="sweep-bench-") as tmp:
        spec_file = Path(tmp) / "spec.toml"
        spec_file.write_text(SPEC.format(stop=args.stop_time))
        t0 = time.perf_counter()
        prepared = prepare(SweepSpec.load(spec_file), args.fmu_dir)
        n = len(prepared.runs)
        print(f"{n} runs of the star, {args.stop_time:g} s simulated each; cores: {os.cpu_count()}; "
              f"prepare (build check, spec check): {time.perf_counter() - t0:.2f} s")
        seq, par = [], []
        for k in range(args.repeat):   # alternate the order, so a change in the machine's load hits both kinds
            for kind in (("seq", "dask") if k % 2 == 0 else ("dask", "seq")):
                load = os.getloadavg()[0]
                if kind == "seq":
                    wall, cpu, own = _timed(lambda: _sequential(prepared))
                    seq.append(wall)
                    label = "one after another"
                else:
                    wall, cpu, own = _timed(lambda: _dask(prepared, Path(tmp) / f"out{k}", args.workers))
                    par.append(wall)
                    label = f"on Dask, {args.workers} workers"
                print(f"{label:>22}: {wall:6.2f} s wall; CPU s: the runs' processes {cpu:6.2f} ({cpu / wall:.2f} "
                      f"cores busy), this process {own:5.2f}; load average at start {load:.2f}", flush=True)
        t_seq, t_dask = sum(seq) / len(seq), sum(par) / len(par)
        print(f"ratio Dask / one after another: {t_dask / t_seq:.3f} (mean wall times; ideal 1/{args.workers} = "
              f"{1 / args.workers:.3f}; target <= 0.6)")


if __name__ == "__main__":
    main()
    leave(0)
