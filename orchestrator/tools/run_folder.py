"""A run into a folder, as ``delta-cosim run`` makes it: results.csv streamed, then metrics.json and the figures;
and the ``run`` command itself (:func:`add_parser`, :func:`cmd_run`, its printed :func:`summary`).

The command line, the sweep's tasks and the benchmarks run scenarios through :func:`run_into_folder`.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..common.errors import CosimError, ScenarioError
from ..common.notes import note
from ..common.process import write_file
from ..outputs.progress import Progress
from .arguments import SCENARIO_FILES, add_run_options, add_scenario, scenario_from_args
from .prepare import built_fmus, planner_settings


def output_every(scenario, output_interval) -> int:
    """The output interval (s) as a whole number of master steps (1 when not given)."""
    from components.stepping import whole_steps

    if output_interval is None:
        return 1
    if scenario.ecco is not None:
        raise ScenarioError(f"output_interval {output_interval!r} s: the ecco algorithm varies its steps, so a run "
                            f"under it writes every point", argument="output_interval")
    every = whole_steps(output_interval, scenario.step_size)
    if not every:
        raise ScenarioError(f"output_interval {output_interval!r} s must be a positive whole multiple of the "
                            f"master step {scenario.step_size!r} s", argument="output_interval")
    return every


def results_path(out_dir: Path, scenario, fmt=None) -> Path:
    """The results file of a run of ``scenario`` in ``out_dir``: results.csv or results.parquet, by ``fmt``
    (``--format``) or else the scenario's ``[outputs] format``. Parquet needs pyarrow (the ``parquet``
    extra): without it, a ScenarioError naming the extra."""
    from ..outputs.results_writer import FORMATS

    fmt = fmt or scenario.outputs.get("format", "csv")
    if fmt not in FORMATS:
        raise ScenarioError(f"format {fmt!r} must be one of {list(FORMATS)}", argument="format")
    if fmt == "parquet" and not _installed("pyarrow"):
        raise ScenarioError("format 'parquet' needs pyarrow, which is not installed: pip install "
                            "'delta-cosim[parquet]'", argument="format")
    return Path(out_dir) / f"results.{fmt}"


def _installed(module: str) -> bool:
    import importlib.util

    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):       # ValueError: sys.modules holds None for it (import blocked)
        return False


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
    """What ``run`` records a scenario with: [results.csv (or .parquet, by ``csv_path``) streamed by a background writer (a row
    every ``every`` master steps), the metrics (:func:`metrics_observer`), the plot data], the planner's
    mode and its waypoints (m). The speed benchmark records with the same."""
    from ..outputs.plots import PlotData
    from ..outputs.results_writer import ResultsWriter

    metrics, mode, waypoints = metrics_observer(scenario)
    observers = [ResultsWriter(csv_path, every), metrics, PlotData(scenario.metrics, scenario.step_size)]
    return observers, mode, waypoints


def run_summary(metrics, results, pacer=None) -> dict:
    """What metrics.json holds: the metrics observer's result for the finished run (``results``, the master's
    Results), which FMU ended it (``stopped_by``), an ecco run's steps and bonds (``ecco``) and, for a paced run,
    the pacer's report (``realtime``)."""
    summary = metrics.result(results.wall_time_s, results.calculated)
    summary["stopped_by"] = results.stopped_by
    if results.adaptive is not None:
        summary["ecco"] = results.adaptive
    if pacer is not None:
        summary["realtime"] = pacer.report()
    return summary


def run_into_folder(scenario, paths, out_dir: Path, label: str, output_interval=None, plots: bool = True, realtime=None,
             plotter=None, fmt=None, watchers=(), steer=None, progress=None):
    """Run, streaming results.csv (kept also when an FMU fails), then metrics.json and the plots.

    ``fmt``: the results file's format (:func:`results_path`; None: the scenario's). An interrupted run
    (Ctrl-C, SIGTERM) keeps its rows and writes metrics.json for them, ``stopped_by`` the signal's name.
    ``realtime``: a real-time factor to pace the run at, or the :class:`~orchestrator.cosim.realtime.Pacer` to pace
    it with (None: as fast as it goes). ``plotter``: the
    :class:`~orchestrator.outputs.plot_process.PlotProcess` that draws the plots (started here when not given; the
    sooner it starts, the more of its matplotlib import the run hides). ``watchers``: more observers of the rows
    (``serve``'s live view); ``steer``: the master's steering hook (:func:`orchestrator.cosim.master.run`);
    ``progress``: what is told of each step (default: the progress bar, labelled ``label``)."""
    from ..outputs.plot_process import PlotProcess

    plotter = plotter or (PlotProcess() if plots and scenario.metrics else None)
    try:
        return _run_and_record(scenario, paths, out_dir, label, output_interval, plotter, realtime, plots, fmt,
                               (list(watchers), steer, progress))
    finally:
        if plotter is not None:
            plotter.close()


def _run_and_record(scenario, paths, out_dir, label, output_interval, plotter, realtime, plots=True, fmt=None,
                    live=((), None, None)):
    from ..cosim.master import run
    from ..cosim.realtime import Pacer

    every = output_every(scenario, output_interval)
    target = results_path(out_dir, scenario, fmt)
    out_dir.mkdir(parents=True, exist_ok=True)
    for other in out_dir.glob("results.*"):     # an earlier run's, in the other format: the folder holds one run
        if other.suffix in (".csv", ".parquet") and other != target:
            other.unlink()
    observers, mode, waypoints = recording_observers(scenario, target, every)
    _, metrics, plot_data = observers
    title = f"({mode})" if mode else ""            # the figures' (the progress bar keeps ``label``)
    if plotter is not None and scenario.metrics:     # it makes the figures while the run goes
        plotter.prepare(scenario.metrics, out_dir, waypoints, title)
    pacer = realtime if isinstance(realtime, Pacer) or realtime is None else Pacer(scenario.step_size, realtime)
    for line in scenario.notes:
        note(line)
    try:
        watchers, steer, progress = live
        results = run(scenario, paths, progress or Progress(label), observers=observers + list(watchers),
                      pacer=pacer, report=note, steer=steer)
    except CosimError as exc:
        fate = "; ".join(f"{name}: {what}" for name, what in exc.teardown.items())
        write_file(out_dir / "error.txt", f"{exc}\nFMU instances: {fate}\n")
        if exc.interrupted and exc.results.rows_seen:
            partial = run_summary(metrics, exc.results, pacer)
            partial["stopped_by"] = exc.signal_name
            write_file(out_dir / "metrics.json", json.dumps(partial, indent=2) + "\n")
        raise
    summary = run_summary(metrics, results, pacer)
    if results.stopped_by is not None:
        print(f"delta-cosim: FMU '{results.stopped_by['fmu']}' ended the simulation at "
              f"t = {results.stopped_by['time']:g} s", file=sys.stderr)
    write_file(out_dir / "metrics.json", json.dumps(summary, indent=2) + "\n")
    if plotter is not None and scenario.metrics:
        plotter.run_plots(plot_data, scenario.metrics, out_dir, waypoints, title)
    elif plots and not scenario.metrics:       # a run that only records: its outputs, one panel per FMU
        from ..outputs.plots import outputs_plot

        outputs_plot(plot_data, out_dir, f"({Path(scenario.source).name})")
    return summary, plot_data


def add_parser(subparsers) -> None:
    """The ``run`` command and its arguments, in ``subparsers`` (of :func:`orchestrator.cli.build_parser`)."""
    p = subparsers.add_parser("run", help="co-simulate one scenario (default: the paper's star)")
    add_scenario(p, SCENARIO_FILES + "; or an FMU file, run alone on its DefaultExperiment")
    p.add_argument("--mode", choices=("cartesian", "combined"), help="planner mode (overrides the scenario)")
    p.add_argument("--realtime", action="store_true",
                   help="pace communication points to the wall clock (hardware in the loop); metrics.json "
                        "then reports missed deadlines and lateness under 'realtime'")
    p.add_argument("--realtime-factor", type=float, metavar="F",
                   help="with --realtime: simulated seconds per wall-clock second (default 1; 2 is twice "
                        "as fast)")
    p.add_argument("--interface", choices=("co_simulation", "model_exchange"),
                   help="with FILE.fmu: the interface to run (default: co-simulation if it has it)")
    p.add_argument("--step-size", type=float, metavar="S",
                   help="with FILE.fmu: the communication step in s (default: its DefaultExperiment "
                        "stepSize, else (stop - start) / 500)")
    p.add_argument("--tolerance", type=float, metavar="T",
                   help="with FILE.fmu: relative tolerance of a model-exchange integration (default 1e-8)")
    p.add_argument("--input", metavar="FILE.csv",
                   help="with FILE.fmu: feed its inputs from a CSV file (time in s, then input names)")
    add_run_options(p, "run")
    p.set_defaults(func=cmd_run)


def cmd_run(args) -> None:
    """``delta-cosim run``: the scenario into the output folder (:func:`run_into_folder`), then its :func:`summary`.
    ``args.realtime_factor`` is a real-time factor > 0 when ``args.realtime`` is set (the command line
    checks that), else None."""
    from ..outputs.plot_process import PlotProcess

    plotter = PlotProcess()     # first: it imports matplotlib on the other core while this one prepares the run
    try:
        scenario = scenario_from_args(args, args.mode)
        paths = built_fmus(args.fmu_dir, scenario)
        out = Path(args.out)
        factor = (1.0 if args.realtime_factor is None else args.realtime_factor) if args.realtime else None
        if factor is not None and not factor > 0.0:
            raise ScenarioError(f"realtime_factor {factor!r} must be a number > 0", argument="realtime_factor")
        metrics, _ = run_into_folder(scenario, paths, out, "run", args.output_interval, realtime=factor,
                                     plotter=plotter, fmt=args.format)
    finally:
        plotter.close()
    print(summary(metrics, out, results_path(out, scenario, args.format).name))


def _joints(values, scale: float = 1.0, digits: int = 3) -> str:
    return " ".join(f"{x * scale:9.{digits}f}" for x in values)


def summary(metrics: dict, out_dir: Path, results_name: str = "results.csv") -> str:
    """What ``run`` prints: the steps and the wall time, then (with [metrics]) the plan and each joint's
    tracking errors (mrad), torques (N*m) and torque rates (N*m/s), and what was written where."""
    f = _joints
    own = {f"{step * 1e3:g} ms" for step in metrics.get("fmu_steps_s", {}).values()}
    rates = "" if len(own) <= 1 else " (" + ", ".join(f"{name} {step * 1e3:g} ms" for name, step in
                                                     metrics["fmu_steps_s"].items()) + ")"
    steps = f"{metrics['step_size_s'] * 1e3:g} ms{rates}"
    if metrics.get("ecco"):
        e = metrics["ecco"]
        steps = "none taken (ecco)" if e["min_step_size_s"] is None else \
            f"{e['min_step_size_s'] * 1e3:g} to {e['max_step_size_s'] * 1e3:g} ms (ecco)"
    lines = [f"mode {metrics.get('mode') or '-'}: {metrics['steps']} steps of {steps} in "
             f"{metrics['wall_time_s']:.2f} s (real-time factor {metrics['real_time_factor']:.2f})"]
    if "peak_tracking_error_rad" not in metrics:      # a run without [metrics]: it only recorded
        lines.append(f"written to {out_dir}/ ({results_name}, metrics.json, outputs.png)")
        return "\n".join(lines)
    if "plan_duration_s" in metrics:
        scale = metrics.get("plan_time_scale", 1.0)
        lines.append(f"plan: {metrics['plan_duration_s']:.4g} s" + (f", slowed {scale:.4g}x to meet the joint limits"
                                                                    if scale != 1.0 else ""))
    lines += ["                              joint 1   joint 2   joint 3",
              f"peak tracking error [mrad] {f(metrics['peak_tracking_error_rad'], 1e3)}",
              f"rms tracking error [mrad]  {f(metrics['rms_tracking_error_rad'], 1e3)}",
              f"peak torque [N*m]          {f(metrics['peak_torque_Nm'])}",
              f"rms torque [N*m]           {f(metrics['rms_torque_Nm'])}",
              f"peak torque rate [N*m/s]   {f(metrics['peak_torque_rate_Nm_per_s'], 1, 1)}"]
    if "peak_ref_jerk_rad_per_s3" in metrics:
        lines.append(f"peak ref jerk [rad/s^3]    {f(metrics['peak_ref_jerk_rad_per_s3'], 1, 1)}")
    if "peak_path_deviation_m" in metrics:
        lines.append(f"peak path deviation from the straight segments: {metrics['peak_path_deviation_m'] * 1e3:.3f} mm")
    lines.append(f"written to {out_dir}/ ({results_name}, metrics.json, *.png)")
    return "\n".join(lines)
