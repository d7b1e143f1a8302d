"""The worker side of a study: a process that keeps the FMU files, their extraction and their loaded libraries
from one trial to the next, and runs each trial's co-simulations when asked (:func:`host_main`).

``python -m orchestrator.tools.tune FOLDER`` (:data:`HOST`) is started by a trial's task
(:mod:`orchestrator.tools.tune.task`) on its worker, with the FMU files written into FOLDER. It reads one
request a line on stdin, a JSON object ``{"runs": [{"label", "document", "trace", "record"}, ...], "files":
{...}}``, each document a scenario whose FMUs are named by their file names in FOLDER, runs them one after the
other, and answers one JSON line per request on its stdout: ``{"runs": [{"label", "status", "metrics",
"loop_s", "trace", "record"}, ...]}``. A study (:mod:`orchestrator.tools.tune`) and a fit
(:mod:`orchestrator.tools.identify`) both send their runs here.

Each run instantiates its FMUs afresh from the files already extracted (our cache folder keeps pythonfmu's
extraction, and their libraries stay loaded in this process), so a run starts where a fresh process would,
without the interpreter, the imports and the extraction of one. A run writes no results.csv and draws no
plots: the metrics observer sees every row, and ``trace`` keeps the tracking error for tune.png. A run that
fails is an answer (its status line), never the end of the process; a crash of an FMU ends the process, and
the task that asked reports it and starts a new one for the next trial. EOF on stdin ends it.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from ...common.errors import CosimError, FmuFileError, ScenarioError

HOST = __spec__.parent
"""The module a host process runs (``python -m``): this package, whose ``__main__`` calls :func:`host_main`."""
TRACE_POINTS = 1000
"""tune.png's tracking-error curves: the largest |error| of any joint in each of this many buckets of the run."""


class ErrorTrace:
    """An observer that keeps |reference - measured| (rad), the largest of any joint, on every row (a held value
    where an FMU steps slower than the master), for tune.png (:meth:`buckets`)."""

    def __init__(self, spec: dict):
        self.spec, self.times, self.errors = spec, [], []

    def start(self, names, steps, fmu_steps=None):
        from ...cosim.recording import signal_columns

        self.ref = signal_columns(names, self.spec["reference"])
        self.meas = signal_columns(names, self.spec["measured"])

    def chunk(self, k, t, rows):
        self.times.append(np.asarray(t, float).copy())
        self.errors.append(np.max(np.abs(rows[:, self.ref] - rows[:, self.meas]), axis=1))

    def finish(self, complete):
        pass

    def buckets(self, count: int = TRACE_POINTS) -> dict:
        """{"time_s": each bucket's last time, "error_rad": its largest error}: no peak is lost."""
        if not self.times:
            return {"time_s": [], "error_rad": []}
        t, e = np.concatenate(self.times), np.concatenate(self.errors)
        edges = np.linspace(0, len(t), min(count, len(t)) + 1).astype(int)
        return {"time_s": [float(t[b - 1]) for b in edges[1:]],
                "error_rad": [float(np.max(e[a:b])) for a, b in zip(edges[:-1], edges[1:])]}


class Recorded:
    """An observer that keeps the columns ``signals`` (scalar names, ``plant.theta[1]``) of every row, and gives
    them at any times (:meth:`at`: linear between rows, as ``[[inputs]]`` reads a file; a time on a row is
    that row's value)."""

    def __init__(self, signals):
        self.signals, self.times, self.rows = list(signals), [], []

    def start(self, names, steps, fmu_steps=None):
        missing = [s for s in self.signals if s not in names]
        if missing:
            raise ScenarioError(f"no recorded signal {missing[0]!r} (the recorded signals are {', '.join(names)})")
        self.columns = [names.index(s) for s in self.signals]

    def chunk(self, k, t, rows):
        self.times.append(np.asarray(t, float).copy())
        self.rows.append(np.asarray(rows[:, self.columns], float))

    def finish(self, complete):
        pass

    def at(self, times) -> dict:
        """{signal: [its value at each of ``times`` (s)]}; ValueError when a time lies outside the rows (a run
        that an FMU ended early)."""
        t, data = np.concatenate(self.times), np.concatenate(self.rows)
        if len(times) and not (t[0] - 1e-9 <= min(times) and max(times) <= t[-1] + 1e-9):
            raise ValueError(f"the run recorded {t[0]!r}-{t[-1]!r} s, not the times asked for "
                             f"({min(times)!r}-{max(times)!r} s)")
        return {s: np.interp(times, t, data[:, j]).tolist() for j, s in enumerate(self.signals)}


def run_one(document: dict, folder: Path, label: str, trace: bool = False, record=None) -> dict:
    """One co-simulation of ``document`` (FMUs by file name in ``folder``): {"label", "status" ("ok" or the
    failure's first line), "metrics" (as metrics.json has them, or None), "loop_s" (the master's loop, s),
    "trace" (:meth:`ErrorTrace.buckets`, when asked and the run completed), "record" ({signal: values} at
    ``record["times"]`` of ``record["signals"]``, when asked and the run completed)}."""
    from ...cosim.master import run
    from ...system.scenario import parse_scenario
    from ..run_folder import metrics_observer, run_summary
    from ..sweep.task import one_line

    out = {"label": label, "status": "ok", "metrics": None, "loop_s": None, "trace": None, "record": None}
    try:
        scenario = parse_scenario(document, f"{label} run", folder)
        paths = {name: folder / f"{name}.fmu" for name in scenario.built_in}
        metrics = metrics_observer(scenario)[0]
        traced = ErrorTrace(scenario.metrics) if trace else None
        kept = Recorded(record["signals"]) if record else None
        results = run(scenario, paths, None, observers=[metrics] + [o for o in (traced, kept) if o is not None])
    except CosimError as exc:
        out["status"] = one_line(str(exc)) or type(exc).__name__
        out["loop_s"] = getattr(exc.results, "wall_time_s", None)
        return out
    except (ScenarioError, FmuFileError) as exc:     # e.g. the controller refused a gain at initialisation
        out["status"] = one_line(str(exc)) or type(exc).__name__
        return out
    except Exception as exc:   # anything else is this run's failure too, not the end of the host
        out["status"] = f"unexpected error in the run: {type(exc).__name__}: {one_line(str(exc))}"
        return out
    out["metrics"] = run_summary(metrics, results)
    out["loop_s"] = results.wall_time_s
    if traced is not None:
        out["trace"] = traced.buckets()
    if kept is not None:
        try:
            out["record"] = kept.at(record["times"])
        except ValueError as exc:
            out["status"] = str(exc)
    return out


def serve(request: dict, folder: Path) -> dict:
    """The answer to one request: each of its runs (:func:`run_one`), in order, and the time they took. The
    request's ``files`` ({name: text}, e.g. an ``[[inputs]]`` table its runs read) are written into ``folder``
    first."""
    t0 = time.perf_counter()
    for name, text in request.get("files", {}).items():
        (folder / Path(name).name).write_text(text)
    runs = [run_one(r["document"], folder, r["label"], r.get("trace", False), r.get("record"))
            for r in request["runs"]]
    return {"runs": runs, "host_s": time.perf_counter() - t0, "pid": os.getpid()}


def _leave_with_parent(every: float = 1.0) -> None:
    """End this process, whatever it is doing, once the process that started it is gone (a worker that died
    while an FMU hangs would otherwise leave it running): a thread that looks every ``every`` s."""
    import threading

    parent = os.getppid()

    def watch():
        while os.getppid() == parent:
            time.sleep(every)
        os._exit(1)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def host_main(argv=None) -> int:
    """The host's process: requests from stdin, answers on the stdout it was started with. Anything else that
    writes to stdout (an FMU's own print, C code included) goes to stderr instead, so an answer is never
    interleaved with it."""
    (folder,) = sys.argv[1:] if argv is None else argv
    _leave_with_parent()
    answers = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    for line in sys.stdin:
        if line.strip():
            answers.write(json.dumps(serve(json.loads(line), Path(folder))) + "\n")
            answers.flush()
    answers.close()
    return 0
