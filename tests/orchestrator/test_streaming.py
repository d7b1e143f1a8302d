"""Results stream to disk: an output interval thins the file, not the metrics; memory stays flat; nothing is left in /tmp."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import orchestrator.tools.run_folder as run_folder
from orchestrator.cli import main
from orchestrator.system.scenario import DEFAULT_SCENARIO


@pytest.fixture(scope="module")
def fmu_dir(fmu_paths):
    return str(next(iter(fmu_paths.values())).parent)


def _rows(path):
    return (path / "results.csv").read_text().splitlines()


def test_output_interval_thins_rows_but_not_metrics(tmp_path, fmu_dir):
    assert main(["run", "--stop-time", "0.5", "--out", str(tmp_path / "all"), "--fmu-dir", fmu_dir]) == 0
    assert main(["run", "--stop-time", "0.5", "--output-interval", "0.01", "--out", str(tmp_path / "thin"),
                 "--fmu-dir", fmu_dir]) == 0
    every, thin = _rows(tmp_path / "all"), _rows(tmp_path / "thin")
    assert len(every) == 1 + 1001 and len(thin) == 1 + 51
    assert thin[0] == every[0]
    assert thin[1:] == every[1::20]             # the same rows, to the last digit
    full = json.loads((tmp_path / "all" / "metrics.json").read_text())
    sparse = json.loads((tmp_path / "thin" / "metrics.json").read_text())
    for key in ("peak_tracking_error_rad", "rms_tracking_error_rad", "peak_torque_rate_Nm_per_s",
                "peak_ref_jerk_rad_per_s3", "peak_path_deviation_m", "steps"):
        assert sparse[key] == full[key], key


def test_output_interval_must_be_a_multiple_of_the_step(tmp_path, fmu_dir, capsys):
    assert main(["run", "--stop-time", "0.1", "--output-interval", "0.0007", "--out", str(tmp_path),
                 "--fmu-dir", fmu_dir]) == 2
    err = capsys.readouterr().err
    assert "0.0007" in err and "0.0005" in err


def test_failure_keeps_the_last_row_before_it(tmp_path, fmu_dir):
    text = DEFAULT_SCENARIO.read_text().replace('step_size_parameter = "sample_time"',
                                                'step_size_parameter = "sample_time"\n'
                                                '[fmus.controller.parameters]\n"Kp[1]" = 1e7')
    (tmp_path / "unstable.toml").write_text(text.replace("stop_time = 10.0", "stop_time = 1.0"))
    code = main(["run", str(tmp_path / "unstable.toml"), "--output-interval", "0.1", "--out", str(tmp_path / "o"),
                 "--fmu-dir", fmu_dir])
    assert code == 1
    error = (tmp_path / "o" / "error.txt").read_text()
    failed_at = float(error.split("fmi2DoStep failed at t = ")[1].split(" s")[0])
    last = float(_rows(tmp_path / "o")[-1].split(",")[0])
    assert 0.0 < failed_at < 0.1          # before the first output interval ...
    assert last == pytest.approx(failed_at, abs=1e-9)   # ... yet its last row is written


def _vm_rss_kib() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


def test_memory_stays_flat_along_a_long_run(tmp_path, fmu_dir, monkeypatch):
    """RSS sampled along a 20 s run (40,000 steps) of the command line: it does not grow with the steps.
    (Holding the rows, as the first round did, grows about 1 KB a step: 40 MB here.)"""
    samples = {}

    class Sampling(run_folder.Progress):
        def __call__(self, k, n):
            if k % 2000 == 0:
                samples[k] = _vm_rss_kib()

    monkeypatch.setattr(run_folder, "Progress", Sampling)
    assert main(["run", "--stop-time", "20", "--output-interval", "0.01", "--out", str(tmp_path),
                 "--fmu-dir", fmu_dir]) == 0
    growth = samples[40000] - samples[8000]       # after the first fifth, where buffers reached size
    assert growth < 4096, f"RSS grew by {growth} KiB from step 8000 to 40000: {samples}"


def test_a_run_leaves_no_temporary_folder(tmp_path, fmu_dir):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {**os.environ, "TMPDIR": str(tmp)}
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", "--stop-time", "0.05",
                          "--out", str(tmp_path / "o"), "--fmu-dir", fmu_dir], env=env, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert (tmp_path / "o" / "metrics.json").exists()
    assert list(tmp.iterdir()) == []


def test_an_interrupt_inside_add_leaves_whole_rows_only():
    """Ctrl-C can land while the recorder takes a row (found by benchmarks/reliability.py): what it
    hands on at the end is whole rows, each with its own time, and the interrupted row is not among them."""
    from orchestrator.cosim.recording import MemoryObserver, Recorder

    def interrupted(row):
        yield from row[:2]
        raise KeyboardInterrupt

    memory = MemoryObserver()
    recorder = Recorder([memory], chunk=4)
    recorder.start(["a", "b", "c"], 10, {})
    for k in range(6):
        recorder.add(k, k * 0.5, [k, 10 * k, 100 * k])
    with pytest.raises(KeyboardInterrupt):
        recorder.add(6, 3.0, interrupted([6, 60, 600]))
    recorder.finish(False)
    t, rows = memory.arrays()
    assert t.tolist() == [0.5 * k for k in range(6)]
    assert rows.tolist() == [[k, 10 * k, 100 * k] for k in range(6)]
    assert recorder.last_time == 2.5


def test_rows_given_as_lists_are_recorded_as_rows_given_any_other_way():
    """A row of floats goes in with one struct pack_into, whatever sequence it is (the master's are lists):
    the same floats either way (negative zero, infinities and whole numbers among them), in the same chunks,
    as the values packed one by one."""
    import random
    import struct

    from orchestrator.cosim.recording import MemoryObserver, Recorder

    rng = random.Random(3)
    rows = [[rng.uniform(-1e3, 1e3) for _ in range(4)] + [rng.choice([-0.0, 0.0, float("inf"), -float("inf"), 7])]
            for _ in range(50)]
    got = []
    for make in (list, tuple, iter):
        memory = MemoryObserver()
        recorder = Recorder([memory], chunk=8)
        recorder.start(list("abcde"), len(rows) - 1, {})
        for k, row in enumerate(rows):
            recorder.add(k, k * 0.25, make(row))
        recorder.finish(True)
        t, data = memory.arrays()
        got.append((struct.pack(f"{t.size}d", *t.tolist()), struct.pack(f"{data.size}d", *data.ravel().tolist())))
    assert got[0] == got[1] == got[2]
    assert got[0][1] == struct.pack(f"{5 * len(rows)}d", *(float(v) for row in rows for v in row))
