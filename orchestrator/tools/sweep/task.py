"""One run of a sweep: the Dask task (:func:`run_task`) and the fresh process it starts (:func:`run_main`).

The task writes the FMU files (shipped as bytes) and the run's scenario into a temporary folder of its
own, starts ``python -m orchestrator.tools.sweep SCENARIO OUT`` there (:data:`RUNNER`; the package's
``__main__`` calls :func:`run_main`) and waits for it: a run that fails, or an FMU that crashes its
process, cannot touch another run or the worker. Neither imports Dask.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from ...common.errors import CosimError, ScenarioError
from ...common.process import remove_folder, temporary_folder, write_file
from ...system.load import load_scenario
from .toml_writer import toml_text

RUNNER = __spec__.parent
"""The module a run's process runs (``python -m``): this package, whose ``__main__`` calls :func:`run_main`."""


def one_line(text: str) -> str:
    """A run's error as one line: the first line of the message, and the FMU's own first error, if logged."""
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    if not lines:
        return ""
    logged = next((ln for ln in lines[1:] if ln.startswith(("[ERROR]", "[FATAL]"))), None)
    return lines[0] + (f" -- {logged.split(']', 1)[1].strip()}" if logged else "")


def write_fmus(folder: Path, fmus: dict) -> None:
    """The FMU files a task is shipped (``fmus``: {file name: bytes}) written into ``folder``."""
    for name, data in fmus.items():
        (Path(folder) / name).write_bytes(data)


def crash(code: int, stderr: str) -> str:
    """A run's process that ended with no error.txt, as one line: its exit status or the signal that killed it,
    and the last line it wrote to stderr that is not its progress bar."""
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        what = f"the run's process was killed by {name}"
    else:
        what = f"the run's process exited with status {code}"
    tail = [ln.strip() for ln in stderr.splitlines() if ln.strip() and not ln.startswith("run [")]
    return what + (f": {tail[-1]}" if tail else "")


def run_task(index: int, document: dict, fmus: dict, timeout=None) -> dict:
    """The Dask task of one run: write the FMUs (``fmus``: {file name: bytes}) and the run's scenario
    (``document``: built-in FMUs by name, other FMUs by file name) into a temporary folder of its own,
    run ``python -m orchestrator.tools.sweep`` there and wait for it (at most ``timeout`` s), then remove the folder.

    Returns {"index", "exit_code", "status" ("ok" or the one-line error), "metrics" (metrics.json, or None),
    "wall_time_s" (the whole run: process start to exit), "host"}. Never raises for a failed run.
    """
    import socket

    folder = Path(temporary_folder(f"delta-sweep-{index}-"))
    try:
        write_fmus(folder, fmus)
        scenario = folder / "scenario.toml"
        scenario.write_text(toml_text(document))
        out = folder / "out"
        cmd = [sys.executable, "-m", RUNNER, str(scenario), str(out)]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(cmd, cwd=folder, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                                  timeout=timeout)
            code, stderr = proc.returncode, proc.stderr
        except subprocess.TimeoutExpired:   # subprocess.run has killed it
            code, stderr = None, ""
        wall = time.perf_counter() - t0
        metrics = None
        if code is None:
            status = f"timed out: still running after {timeout:g} s, stopped"
        elif code == 0 and (out / "metrics.json").is_file():
            status, metrics = "ok", json.loads((out / "metrics.json").read_text())
        elif (out / "error.txt").is_file():
            status = one_line((out / "error.txt").read_text()) or crash(code, stderr)
        else:
            status = crash(code, stderr)
        if code == 0 and status != "ok":
            code = 1
        return {"index": index, "exit_code": code, "status": status, "metrics": metrics, "wall_time_s": wall,
                "host": socket.gethostname()}
    finally:
        remove_folder(str(folder))


def run_main(argv=None) -> int:
    """The run's process: ``python -m orchestrator.tools.sweep SCENARIO OUT``; our FMUs are ``<name>.fmu``
    beside SCENARIO.

    Writes OUT/metrics.json (exit 0), or OUT/error.txt: 1 the co-simulation failed, 2 the scenario or an FMU
    was refused, 130 interrupted. Metrics as ``delta-cosim run`` computes them; no plots, and results.csv
    keeps the first and last rows only (the metrics use every step).
    """
    from ...common.errors import FmuFileError
    from ..run_folder import run_into_folder

    scenario_path, out = (sys.argv[1:] if argv is None else argv)
    out = Path(out)
    try:
        scenario = load_scenario(scenario_path)
        paths = {name: Path(scenario_path).parent / f"{name}.fmu" for name in scenario.built_in}
        run_into_folder(scenario, paths, out, "run", scenario.stop_time - scenario.start_time, plots=False)
    except CosimError as exc:   # run_into_folder wrote error.txt
        return 130 if exc.interrupted else 1
    except (ScenarioError, FmuFileError, FileNotFoundError) as exc:
        out.mkdir(parents=True, exist_ok=True)
        write_file(out / "error.txt", f"{exc}\n")
        return 2
    except KeyboardInterrupt:
        return 130
    return 0
