"""Peak and current memory of `delta-cosim run` on long runs (results streamed to disk), and the results
file of the hour in both formats.

Each case runs the command line in a fresh process that samples its own current RSS
(/proc/self/status VmRSS) every 5 % of the steps and reports its peak (ru_maxrss):
  10 s and 300 s simulated with every step written, 1 h simulated with --output-interval 0.01.
Then the hour on the native plant (DeltaPlantNative, every step written: 7.2 million rows) with
--format csv and --format parquet: the file's size, the CPU time of the process that wrote it (its
rusage, taken when the run waited for it to end) and how long the run waited for it after the loop.
Run: python benchmarks/memory.py [--skip-hour]      (the hours take about 15 minutes here)
"""
import argparse
import json
import subprocess
import sys
import tempfile
import time

CHILD = r"""
import json, resource, sys
import orchestrator.cli as cli
import orchestrator.tools.run_folder as run_folder
samples = []
class Sampling(run_folder.Progress):
    def __call__(self, k, n):
        super().__call__(k, n)
        if k % max(1, n // 20) == 0:
            with open("/proc/self/status") as fh:
                samples.append((k, next(int(l.split()[1]) for l in fh if l.startswith("VmRSS:"))))
run_folder.Progress = Sampling
import time
from orchestrator.outputs import results_writer
writer = {}
finish = results_writer.ResultsWriter.finish
def timed_finish(self, complete):
    t0 = time.perf_counter()
    try:
        return finish(self, complete)
    finally:       # the writer is waited for by now: the children's rusage is its own (the plots' is not yet)
        used = resource.getrusage(resource.RUSAGE_CHILDREN)
        writer.update(tail_s=time.perf_counter() - t0, cpu_s=used.ru_utime + used.ru_stime)
results_writer.ResultsWriter.finish = timed_finish
code = cli.main(sys.argv[1:])
print("RESULT " + json.dumps({"code": code, "samples": samples, "writer": writer,
                              "peak_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}), flush=True)
from orchestrator.common.process import leave
leave(code)
"""


def case(stop_time: float, interval, out: str, fmu_dir: str, extra=()) -> dict:
    args = ["run", "--stop-time", str(stop_time), "--out", out, "--fmu-dir", fmu_dir, *extra]
    if interval:
        args += ["--output-interval", str(interval)]
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", CHILD, *args], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    line = [s for s in proc.stdout.splitlines() if s.startswith("RESULT ")]
    if proc.returncode != 0 or not line:
        raise SystemExit(f"run failed ({proc.returncode}): {proc.stderr[-2000:]}")
    result = json.loads(line[-1][7:])
    from pathlib import Path

    if Path(out, "results.parquet").is_file():
        import pyarrow.parquet as pq

        rows, size = pq.ParquetFile(Path(out, "results.parquet")).metadata.num_rows, Path(out, "results.parquet").stat().st_size
    else:
        with open(f"{out}/results.csv") as fh:
            rows = sum(1 for _ in fh) - 1
        size = Path(out, "results.csv").stat().st_size
    return {"wall_s": wall, "rows": rows, "size_bytes": size, **result}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--skip-hour", action="store_true", help="leave out the 1 h case")
    args = ap.parse_args()
    from fmus.build import ensure_fmus

    fmu_dir = tempfile.mkdtemp(prefix="mem_fmus_")
    ensure_fmus(fmu_dir)
    cases = [(10.0, None), (300.0, None)] + ([] if args.skip_hour else [(3600.0, 0.01)])
    print(f"{'simulated':>10} {'interval':>9} {'rows':>9} {'wall':>8} {'peak RSS':>9}   current RSS at 5 %, 50 %, 100 %")
    for stop, interval in cases:
        with tempfile.TemporaryDirectory(prefix="mem_out_") as out:
            r = case(stop, interval, out, fmu_dir)
        s = dict(r["samples"])
        ks = sorted(s)
        picks = [s[ks[1]], s[ks[len(ks) // 2]], s[ks[-1]]]
        print(f"{stop:>9.0f}s {str(interval or 'step'):>9} {r['rows']:>9} {r['wall_s']:>7.1f}s "
              f"{r['peak_kib'] / 1024:>7.1f}MB   " + ", ".join(f"{v / 1024:.1f} MB" for v in picks), flush=True)
    if args.skip_hour:
        return
    print("the hour on the native plant, every step written, in each format:")
    for fmt in ("csv", "parquet"):
        with tempfile.TemporaryDirectory(prefix="mem_out_") as out:
            r = case(3600.0, None, out, fmu_dir, ("--plant", "DeltaPlantNative", "--format", fmt))
        w = r["writer"]
        print(f"  results.{fmt:<8} {r['rows']:>9} rows, {r['size_bytes'] / 1e6:8.1f} MB; the writing process's CPU "
              f"{w['cpu_s']:.1f} s (on the other core, during the loop); waited for after the loop {w['tail_s']:.2f} s; "
              f"whole run {r['wall_s']:.0f} s, peak RSS of the run's process {r['peak_kib'] / 1024:.1f} MB", flush=True)


if __name__ == "__main__":
    main()
