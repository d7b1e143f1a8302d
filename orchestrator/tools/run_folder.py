"""A run into a folder, as ``delta-cosim run`` makes it: results.csv streamed, then metrics.json and the figures.

The command line, the sweep's tasks and the benchmarks run scenarios through :func:`run_into_folder`.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..common.errors import CosimError, ScenarioError
from ..common.process import write_file
from ..outputs.progress import Progress
from .prepare import planner_settings


def output_every(scenario, output_interval) -> int:
    """The output interval (s) as a whole number of master steps (1 when not given)."""
    from components.stepping import whole_steps

    if output_interval is None:
        return 1
    every = whole_steps(output_interval, scenario.step_size)
    if not every:
        raise ScenarioError(f"output_interval {output_interval!r} s must be a positive whole multiple of the "
                            f"master step {scenario.step_size!r} s", argument="output_interval")
    return every


def metrics_observer(scenario):
    """(the observer that computes a run's metrics, the planner's mode, its waypoints (m)): the scenario's
    [metrics] (:class:`~orchestrator.outputs.metrics.MetricsObserver`), or only the generic ones without it."""
    from ..outputs.metrics import MetricsObserver, RunMetrics

    settings = planner_settings(scenario)
    mode = settings.mode if settings is not None else ""
    waypoints = settings.waypoint_array() if settings is not None else None
    metrics = MetricsObserver(scenario.metrics, scenario.step_size, mode, waypoints) if scenario.metrics \
        else RunMetrics(scenario.step_size)
    return metrics, mode, waypoints


def recording_observers(scenario, csv_path: Path, every: int = 1):
    """What ``run`` records a scenario with: [results.csv streamed by a background writer (a row
    every ``every`` master steps), the metrics (:func:`metrics_observer`), the plot data], the planner's
    mode and its waypoints (m). The speed benchmark records with the same."""
    from ..outputs.plots import PlotData
    from ..outputs.results_csv import CsvWriter

    metrics, mode, waypoints = metrics_observer(scenario)
    observers = [CsvWriter(csv_path, every), metrics, PlotData(scenario.metrics, scenario.step_size)]
    return observers, mode, waypoints


def run_summary(metrics, results, pacer=None) -> dict:
    """What metrics.json holds: the metrics observer's result for the finished run (``results``, the master's
    Results), which FMU ended it (``stopped_by``) and, for a paced run, the pacer's report (``realtime``)."""
    summary = metrics.result(results.wall_time_s, results.calculated)
    summary["stopped_by"] = results.stopped_by
    if pacer is not None:
        summary["realtime"] = pacer.report()
    return summary


def tell(line: str) -> None:
    """A line about the run (an algebraic loop found, a key ignored) on stderr, as the command line says it."""
    print(f"delta-cosim: {line}", file=sys.stderr, flush=True)


def run_into_folder(scenario, paths, out_dir: Path, label: str, output_interval=None, plots: bool = True, realtime=None,
             plotter=None):
    """Run, streaming results.csv (kept also when an FMU fails), then metrics.json and the plots.

    ``realtime``: a real-time factor to pace the run at (None: as fast as it goes). ``plotter``: the
    :class:`~orchestrator.outputs.plots.PlotProcess` that draws the plots (started here when not given; the
    sooner it starts, the more of its matplotlib import the run hides)."""
    from ..outputs.plots import PlotProcess

    plotter = plotter or (PlotProcess() if plots and scenario.metrics else None)
    try:
        return _run_and_record(scenario, paths, out_dir, label, output_interval, plotter, realtime, plots)
    finally:
        if plotter is not None:
            plotter.close()


def _run_and_record(scenario, paths, out_dir, label, output_interval, plotter, realtime, plots=True):
    from ..cosim.master import run
    from ..cosim.realtime import Pacer

    every = output_every(scenario, output_interval)
    out_dir.mkdir(parents=True, exist_ok=True)
    observers, mode, waypoints = recording_observers(scenario, out_dir / "results.csv", every)
    _, metrics, plot_data = observers
    pacer = None if realtime is None else Pacer(scenario.step_size, realtime)
    try:
        results = run(scenario, paths, Progress(label), observers=observers, pacer=pacer, report=tell)
    except CosimError as exc:
        fate = "; ".join(f"{name}: {what}" for name, what in exc.teardown.items())
        write_file(out_dir / "error.txt", f"{exc}\nFMU instances: {fate}\n")
        raise
    summary = run_summary(metrics, results, pacer)
    if results.stopped_by is not None:
        print(f"delta-cosim: FMU '{results.stopped_by['fmu']}' ended the simulation at "
              f"t = {results.stopped_by['time']:g} s", file=sys.stderr)
    write_file(out_dir / "metrics.json", json.dumps(summary, indent=2) + "\n")
    if plotter is not None and scenario.metrics:
        plotter.run_plots(plot_data, scenario.metrics, out_dir, waypoints, f"({mode})" if mode else "")
    elif plots and not scenario.metrics:       # a run that only records: its outputs, one panel per FMU
        from ..outputs.plots import outputs_plot

        outputs_plot(plot_data, out_dir, f"({Path(scenario.source).name})")
    return summary, plot_data
