"""Speed of a study (delta-cosim tune): trials per minute on 1 and on 2 workers, the same study, and what a
trial costs beyond the loops of its runs.

The study: the paper's star, tuned over its first --stop-time seconds (default 2), --trials trials (default 24),
seed 1, both robustness runs (three co-simulations a trial). Each pass is orchestrator.tools.tune's whole
study as the command runs it (orchestrator.tools.tune.run.finish_study, nothing written): LocalCluster start,
scattering the FMUs, every trial, the hosts' shutdown. Trials per minute = trials / that wall time.

Per trial: its wall time (task start to end, on the worker) against the loop time of its runs (the master's
loops, as each run's metrics report them). A worker's first trial starts its host process (the interpreter,
the imports, the FMUs loaded); the others reuse it. Both ratios are printed, and the host's start-up apart.

--repeat K alternates the passes (1 worker, 2 workers, 2, 1, ...) and prints the mean.

Run: python benchmarks/tune_speed.py [--trials 24] [--stop-time 2] [--repeat 1] [--scenario star]
"""
import argparse
import os
import statistics
import time

from fmus import FMU_DIR
from orchestrator.common.process import leave
from orchestrator.tools.tune.problem import prepare_study
from orchestrator.tools.tune.run import finish_study


def _pass(problem, workers, fmu_dir):
    t0 = time.perf_counter()
    study, data = finish_study(problem, None, workers, None, None, fmu_dir)
    wall = time.perf_counter() - t0
    reused = [t for t in study.trials if not t.report.get("host_started") and t.outcome.loop_s]
    started = [t for t in study.trials if t.report.get("host_started") and t.outcome.loop_s]
    ratio = lambda ts: statistics.median(t.report["wall_time_s"] / t.outcome.loop_s for t in ts) if ts else None  # noqa: E731
    return wall, study, ratio(reused), ratio(started), started


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=None, help="a scenario file or built-in name (default: the star)")
    ap.add_argument("--trials", type=int, default=24)
    ap.add_argument("--stop-time", type=float, default=2.0)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--fmu-dir", default=FMU_DIR)
    args = ap.parse_args()
    problem = prepare_study(args.scenario, trials=args.trials, stop_time=args.stop_time, seed=1,
                            fmu_dir=args.fmu_dir)
    print(f"study: {problem.path.name}, {args.trials} trials over {args.stop_time:g} s, robustness "
          f"{list(problem.spec.robustness)}, {len(problem.space)} gains; cores: {os.cpu_count()}")
    rates = {1: [], 2: []}
    for k in range(args.repeat):
        for workers in ((1, 2) if k % 2 == 0 else (2, 1)):
            load = os.getloadavg()[0]
            wall, study, reused, started, first = _pass(problem, workers, args.fmu_dir)
            rate = 60.0 * len(study.trials) / wall
            rates[workers].append(rate)
            host = statistics.median(t.report["wall_time_s"] - t.outcome.loop_s for t in first) if first else 0.0
            print(f"{workers} worker(s): {wall:6.2f} s, {rate:6.1f} trials per minute; a trial's wall time / the "
                  f"loop time of its runs: {reused:.3f} (host reused), {started:.3f} (host started: "
                  f"+{host:.2f} s); load average at start {load:.2f}", flush=True)
    one, two = statistics.mean(rates[1]), statistics.mean(rates[2])
    print(f"trials per minute: 1 worker {one:.1f}, 2 workers {two:.1f}: {two / one:.2f}x (goal >= 1.6x)")


if __name__ == "__main__":
    main()
    leave(0)
