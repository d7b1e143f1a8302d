"""Faults on the output path of a real `delta-cosim run`: SIGTERM handled as Ctrl-C is, a write that fails for
want of room said in one line (not a bug), a writer that falls behind a fast loop losing no row, and a long
Parquet run in flat memory."""
import os
import re
import resource
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import orchestrator
from orchestrator.outputs.results_writer import ResultsWriter

H = 5e-4


@pytest.fixture(scope="module")
def fmu_dir(fmu_paths):
    return str(next(iter(fmu_paths.values())).parent)


def _command(out: Path, fmu_dir: str, *extra) -> list:
    return [sys.executable, "-m", "orchestrator.cli", "run", "--plant", "DeltaPlantNative", "--out", str(out),
            "--fmu-dir", fmu_dir, *extra]


def _descendants(pid: int) -> set:
    """The processes below ``pid`` now (children, theirs, ...), from /proc."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parents.setdefault(int(stat.rsplit(")", 1)[1].split()[1]), []).append(int(entry.name))
    found, todo = set(), [pid]
    while todo:
        for child in parents.get(todo.pop(), []):
            found.add(child)
            todo.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _whole_rows(path: Path) -> np.ndarray:
    """The rows of results.csv, each with every column, times k * H in order (asserted); their times."""
    lines = path.read_text().splitlines()
    width = len(lines[0].split(","))
    assert all(len(line.split(",")) == width for line in lines[1:])
    times = np.array([float(line.split(",", 1)[0]) for line in lines[1:]])
    assert np.array_equal(np.round(times / H), np.arange(len(times)))
    return times


def test_sigterm_mid_run_keeps_the_rows_writes_metrics_and_leaves_no_process(tmp_path, fmu_dir):
    out = tmp_path / "o"
    proc = subprocess.Popen(_command(out, fmu_dir, "--stop-time", "60"), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    proc.stderr.readline()              # the progress bar's first line: the loop has started
    time.sleep(0.5)
    helpers = _descendants(proc.pid)    # results.csv's writer and the plots' drawer (and its forked half)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err[-2000:]
    said = [line for line in err.splitlines() if not line.startswith("run [")]
    assert len(said) == 1 and said[0].startswith("delta-cosim: run stopped by SIGTERM at t = "), err[-2000:]
    times = _whole_rows(out / "results.csv")
    assert 0 < times[-1] < 60.0
    metrics = __import__("json").loads((out / "metrics.json").read_text())
    assert metrics["stopped_by"] == "SIGTERM" and metrics["steps"] >= len(times) - 1
    kept = float(re.search(r"rows up to t = ([0-9.e+-]+) s are kept", said[0]).group(1))
    assert kept == times[-1]
    assert len(helpers) >= 2
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in helpers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [p for p in helpers if _alive(p)], "a helper process outlived the run"


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_a_write_past_a_size_limit_is_one_line_with_the_rows_kept_and_no_crash_report(tmp_path, fmu_dir, fmt):
    """RLIMIT_FSIZE in the child (no root needed), as a full disk: exit 1, one line naming the file, the OS
    error and the last time in it; that file readable up to that time, no crash.txt, no temporary file."""
    out = tmp_path / "o"
    limit = 1_500_000

    def limited():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    done = subprocess.run(_command(out, fmu_dir, "--stop-time", "10", "--format", fmt), capture_output=True,
                          text=True, preexec_fn=limited, timeout=300)
    said = [line for line in done.stderr.splitlines() if not line.startswith("run [")]
    assert done.returncode == 1 and len(said) == 1, done.stderr[-2000:]
    match = re.fullmatch(rf"delta-cosim: file too large writing {re.escape(str(out / f'results.{fmt}'))}; "
                         r"rows up to t = ([0-9.e+-]+) s are in it", said[0])
    assert match, said[0]
    saved = orchestrator.read_results(out)
    assert saved.time[-1] == float(match.group(1)) and np.array_equal(np.round(saved.time / H),
                                                                      np.arange(len(saved.time)))
    assert 0 < saved.time[-1] < 10.0 and saved.data.shape == (len(saved.time), 27)
    assert sorted(p.name for p in out.iterdir()) == [f"results.{fmt}"]


def test_a_writer_that_falls_behind_a_fast_loop_loses_no_row(tmp_path):
    """Two Reference FMUs (C, microseconds a step) fed a ramp; results.csv's writer is stopped (SIGSTOP) for a
    while in the middle of the run, so that the pipe fills and the loop waits for it: every row arrives, whole,
    and the file equals the rows the run recorded in memory."""
    from conformance import reference_cases as rc

    root = rc.reference_root()
    if root is None:
        pytest.skip(rc.SKIP_REASON)
    fmu = root / "fmi2" / "Feedthrough.fmu"
    (tmp_path / "ramp.csv").write_text("time,Float64_continuous_input\n0,0\n5,1\n")
    scenario = tmp_path / "pair.toml"
    scenario.write_text(f"""
[master]
stop_time = 5.0
step_size = 1e-4
[fmus.a]
fmu = "{fmu}"
[fmus.b]
fmu = "{fmu}"
[[connections]]
from = "a.Float64_continuous_output"
to = "b.Float64_continuous_input"
[[inputs]]
file = "ramp.csv"
fmu = "a"
""")
    writer = ResultsWriter(tmp_path / "results.csv")
    stalled = []

    def stall():
        while writer.pid is None:
            time.sleep(0.001)
        time.sleep(0.1)
        os.kill(writer.pid, signal.SIGSTOP)
        stalled.append(time.monotonic())
        time.sleep(0.5)
        os.kill(writer.pid, signal.SIGCONT)

    thread = threading.Thread(target=stall)
    thread.start()
    results = orchestrator.run(scenario, observers=[writer])
    thread.join()
    assert stalled and results.complete and len(results.time) == 50001
    assert results.wall_time_s > 0.5          # the loop waited for the stopped writer: the pipe was full
    saved = orchestrator.read_results(tmp_path / "results.csv")
    assert saved.names == results.names
    assert np.array_equal(saved.time, results.time) and np.array_equal(saved.data, results.data)
    ramp = saved.data[:, saved.names.index("b.Float64_continuous_output")]
    assert np.allclose(ramp, saved.time / 5.0, rtol=0, atol=1e-12)


def _rss_peak_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1])
    raise RuntimeError(f"no VmHWM for process {pid}")


def test_a_long_parquet_run_writes_in_flat_memory(tmp_path):
    """results.parquet's writer holds one row group at most: its peak memory after 4 row groups of the star's
    28 columns and after 16 differs by less than a fifth of what holding the other 12 would take (176 MB)."""
    from orchestrator.outputs.parquet_pipe import ROW_GROUP

    writer = ResultsWriter(tmp_path / "results.parquet")
    names = [f"s[{i}]" for i in range(1, 28)]
    writer.start(names, 16 * ROW_GROUP, {})
    rng = np.random.default_rng(0)
    block = rng.standard_normal((512, 27))
    peaks, k = {}, 0
    for groups in (4, 16):
        while k < groups * ROW_GROUP:
            steps = np.arange(k, k + 512)
            writer.chunk(steps, steps * H, block)
            k += 512
        time.sleep(0.5)                            # the writer takes in what the pipe holds
        peaks[groups] = _rss_peak_kib(writer.pid)
    writer.finish(True)
    import pyarrow.parquet as pq

    assert pq.ParquetFile(tmp_path / "results.parquet").metadata.num_rows == 16 * ROW_GROUP
    held = 12 * ROW_GROUP * 28 * 8 / 1024
    assert peaks[16] - peaks[4] < held / 5, (peaks, held)
