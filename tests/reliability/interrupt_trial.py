"""One Ctrl-C at a given moment of a real `delta-cosim run`, and what it left behind.

:func:`trial` starts the command line in its own process, sends SIGINT after ``delay`` s and
classifies the outcome; it raises AssertionError when anything was lost or left half done.
Used by tests/reliability/test_interrupts.py and by benchmarks/reliability.py (more trials).
"""
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

H = 5e-4
OUTCOMES = ("finished before the interrupt", "in Python's own start-up", "before the run started",
            "between FMU calls", "inside an FMU call", "after the run, while writing results")


def _interpreter_start_up(status: int, err: str) -> bool:
    """The interpreter's own answer to a Ctrl-C that came before our ``main`` ran, with nothing of ours said
    (each line of ours starts "delta-cosim:"; the checkout's path may well hold "delta-cosim"): killed by
    SIGINT, silently before Python's handler is installed or after the traceback of a KeyboardInterrupt in an
    import (of the command line's module, or of the modules it needs), or exit status 1 after the traceback
    of a KeyboardInterrupt in a step of the interpreter's own initialisation ("Fatal Python error:
    init_sys_streams", "init_import_site", the environment's .pth files; "Could not import runpy module").
    Under load the start-up takes tenths of a second, so the early trials land there too."""
    said = err.rstrip().splitlines()
    if any(line.startswith("delta-cosim:") for line in said):
        return False
    if not said:
        return status == -signal.SIGINT
    return said[-1] == "KeyboardInterrupt" and status in (-signal.SIGINT, 1)


def _rows(path):
    lines = path.read_text().splitlines()
    return lines[0].split(","), [float(line.split(",", 1)[0]) for line in lines[1:]]


def trial(out_dir: Path, fmu_dir: str, delay: float, stop_time: float = 2.0, in_run: bool = False) -> str:
    """Interrupt after ``delay`` s from the start, or (``in_run``) from the first progress line."""
    out_dir = Path(out_dir)
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run", "--stop-time", str(stop_time),
                             "--out", str(out_dir), "--fmu-dir", fmu_dir],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = ""
    if in_run:      # the progress bar prints a line every 10 % to a pipe, the first at step 0
        seen = proc.stderr.readline()
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)
    err = seen + err
    csv, error = out_dir / "results.csv", out_dir / "error.txt"
    if proc.returncode == 0:
        return OUTCOMES[0]
    if _interpreter_start_up(proc.returncode, err) and not out_dir.exists():
        return OUTCOMES[1]
    assert proc.returncode == 130, f"exit status {proc.returncode} after a Ctrl-C at {delay:.3f} s:\n{err[-2000:]}"
    if not csv.exists():
        return OUTCOMES[2]
    header, times = _rows(csv)
    assert header[0] == "time" and len(header) > 10
    steps = [round(t / H) for t in times]
    assert steps == list(range(len(steps))), "rows are missing or out of order"
    if not error.exists():   # the run had finished: every row is there
        assert len(times) == round(stop_time / H) + 1, len(times)
        return OUTCOMES[5]
    text = error.read_text()
    at = float(text.split("at t = ")[1].split(" s")[0])
    kept = float(text.split("rows up to t = ")[1].split(" s")[0])
    assert times[-1] == kept, (times[-1], kept)            # every row recorded so far is in the file
    assert math.isclose(kept, at, abs_tol=1e-9) or math.isclose(kept, at - H, abs_tol=1e-9), (kept, at)
    fates = dict(item.split(": ", 1) for item in text.splitlines()[-1].split("FMU instances: ")[1].split("; "))
    if "inside FMU '" in text:
        inside = text.split("inside FMU '")[1].split("'")[0]
        assert fates.pop(inside) == "left allocated after fmi2Fatal", fates
        outcome = OUTCOMES[4]
    else:
        outcome = OUTCOMES[3]
    assert set(fates.values()) == {"terminated and freed"}, fates
    return outcome
