"""The public face: :func:`run` a scenario from Python and get its :class:`~orchestrator.results.Results`.

``orchestrator.run()`` is the command line's ``delta-cosim run`` without the folder: the same scenario, the
same FMUs (built where needed), the same rows and the same metrics, kept in memory (or handed to observers)
instead of written to results.csv and metrics.json.
"""
from __future__ import annotations

from pathlib import Path

from fmus import FMU_DIR

from .common.errors import CosimError, ScenarioError
from .system import scenario as scenarios
from .system.load import load_scenario as load_scenario_file
from .system.scenario import Scenario

__all__ = ["run", "tune", "identify", "load_scenario", "builtin_scenarios", "read_results"]


def builtin_scenarios() -> dict:
    """The scenarios that come with the package.

    Returns
    -------
    dict
        ``{name: path}``, e.g. ``"star"`` (the paper's experiment, the default), ``"star_multibody"`` (its
        plant the MuJoCo model) and ``"star_time_optimal"`` (the plan re-timed by TOPP-RA).
    """
    return {p.stem: p for p in sorted(scenarios.SCENARIO_DIR.glob("*.toml"))}


def load_scenario(scenario=None, stop_time=None) -> Scenario:
    """Read a scenario.

    Parameters
    ----------
    scenario : str, os.PathLike, Scenario or None
        A built-in scenario's name (:func:`builtin_scenarios`), the path of a scenario TOML file, an SSP
        archive, an OSP system structure or an FMU file (run alone on its DefaultExperiment), or a
        :class:`~orchestrator.system.scenario.Scenario`; None: the paper's star.
    stop_time : float, optional
        The simulated time, s, in place of the scenario's.

    Returns
    -------
    Scenario
        The scenario, checked (its FMUs are not opened yet).

    Raises
    ------
    ScenarioError
        The file is missing or wrong; the message names the file, the key and the value.

    Examples
    --------
    >>> import orchestrator
    >>> orchestrator.load_scenario("star_multibody").fmu("plant").fmu
    'DeltaMultibody'
    """
    if isinstance(scenario, Scenario):
        return scenario if stop_time is None else scenario.with_times(stop_time=stop_time)
    if scenario is not None and _is_a_name(scenario):
        named = builtin_scenarios()
        if str(scenario) not in named:
            raise ScenarioError(f"scenario {str(scenario)!r}: no such file, nor a built-in scenario "
                                f"({', '.join(named)})", argument="scenario")
        scenario = named[str(scenario)]
    return load_scenario_file(scenario, stop_time)


def _is_a_name(scenario) -> bool:
    """Whether ``scenario`` is a bare name (no folder, no suffix) that is not a file here: a built-in's name."""
    path = Path(scenario)
    if path.suffix or len(path.parts) != 1:
        return False
    try:
        return not path.exists()
    except OSError:          # a name the file system refuses (too long): not a file here
        return True


def run(scenario=None, *, stop_time=None, mode=None, plant=None, plant_interface=None, fmu_dir=FMU_DIR,
        observers=(), progress=False, keep=True, scheme=None):
    """Co-simulate a scenario, as ``delta-cosim run`` does, and return what it recorded.

    Parameters
    ----------
    scenario : str, os.PathLike, Scenario or None
        What to run (:func:`load_scenario`): a built-in name (``"star"``, ``"star_multibody"``,
        ``"star_time_optimal"``), a path, or a Scenario; None: the paper's star.
    stop_time : float, optional
        The simulated time, s (default: the scenario's).
    mode : {"cartesian", "combined"}, optional
        The planner's method (default: the scenario's).
    plant : str, optional
        A plant FMU file that meets the plant contract, or the name of one of ours (``"DeltaPlantNative"``,
        ``"DeltaPlantNative3"``, ``"DeltaMultibody"``), in place of the scenario's.
    plant_interface : {"co_simulation", "model_exchange"}, optional
        The plant FMU's interface (default: co-simulation if it has it).
    fmu_dir : str or os.PathLike
        Where our FMUs that the scenario names are built when missing or older than their sources,
        relative to the current folder.
    observers : sequence
        Each called with every chunk of rows as results.csv would receive them: a callable ``f(rows)`` gets a
        list of rows, each ``[time, value, ...]`` in results.csv's column order, the values as recorded; an
        observer object of this project (``start``, ``chunk``, ``finish``:
        :mod:`orchestrator.cosim.recording`) is handed the chunks as the master gives them.
    progress : bool
        Show a progress bar on stderr.
    keep : bool
        Keep the rows in memory, in the Results (default). False keeps none (for long runs: the observers see
        every row; the metrics are computed all the same).
    scheme : {"gauss_seidel", "jacobi"}, optional
        The master's scheme, whatever the scenario says (default: the scenario's).

    Returns
    -------
    Results
        The recorded rows (:class:`~orchestrator.results.Results`: ``time``, ``column``, ``vector``,
        ``to_pandas``, ``plot``) and ``metrics``, the dict metrics.json holds.

    Raises
    ------
    ScenarioError
        The scenario or an argument is wrong, an FMU does not fit its role, or one of our FMUs cannot be
        built here (the message names the extra to install); nothing was run.
    InitialisationError
        An FMU refused its parameters or failed to initialise (a ScenarioError).
    FmuFileError
        An FMU file cannot be used.
    CosimError
        An FMU failed, or the run was interrupted; its ``results`` hold the rows kept up to then.

    Examples
    --------
    >>> import orchestrator
    >>> r = orchestrator.run(stop_time=2.0)                          # doctest: +SKIP
    >>> r.metrics["peak_tracking_error_rad"]                          # doctest: +SKIP
    >>> fig = r.plot("plant.theta", "planner.theta_ref")              # doctest: +SKIP
    >>> df = orchestrator.run("star_multibody", stop_time=2.0).to_pandas()   # doctest: +SKIP
    """
    from .cosim.master import run as run_master
    from .cosim.recording import MemoryObserver
    from .outputs.progress import Progress
    from .results import Results
    from .tools.prepare import built_fmus, with_choices
    from .common.notes import note
    from .tools.run_folder import metrics_observer, run_summary

    chosen = with_choices(load_scenario(scenario, stop_time), mode, plant, plant_interface, scheme)
    paths = built_fmus(fmu_dir, chosen)
    metrics, _, _ = metrics_observer(chosen)
    memory = MemoryObserver() if keep else None
    handed = [metrics] + ([memory] if memory is not None else []) + [as_observer(o) for o in observers]
    label = Path(chosen.source).stem
    for line in chosen.notes:
        note(line)
    try:
        done = run_master(chosen, paths, Progress(label) if progress else None, observers=handed,
                          report=note)
    except CosimError as exc:
        exc.results = Results.of(exc.results, {}, *(memory.arrays() if memory is not None else ()))
        raise
    return Results.of(done, run_summary(metrics, done), *(memory.arrays() if memory is not None else ()))


def tune(scenario=None, *, plant=None, plant_interface=None, trials=50, workers=None, scheduler=None,
         stop_time=None, objective="peak", seed=None, trial_timeout=None, fmu_dir=FMU_DIR, out=None,
         progress=False, scheme=None):
    """Find the controller's gains by co-simulation on the plant FMU, as ``delta-cosim tune`` does.

    Trial 0 is the scenario's own gains; the others are asked of optuna's TPE sampler, each a Dask task that
    runs the nominal run and the robustness runs (``[tune] robustness``) on a worker. A trial is feasible when
    every run completes, the robustness runs' objectives are within 3x the nominal's and the peak torque and
    torque rate stay within ``[tune] max_torque`` and ``max_torque_rate`` (:mod:`orchestrator.tools.tune`).

    Parameters
    ----------
    scenario : str, os.PathLike or None
        A scenario TOML file or a built-in scenario's name (default: the paper's star); its ``[tune]`` table
        names the controller instance, its gains, their bounds and the limits.
    plant, plant_interface : str, optional
        The plant FMU (a file or one of ours by name) and its interface, in place of the scenario's.
    trials : int
        Trials in all, trial 0 included.
    workers, scheduler : optional
        A LocalCluster of ``workers`` (default: the cores), or the address of a running Dask scheduler.
    stop_time : float, optional
        The tuned window's end, s (default: the scenario's stop time).
    objective : {"peak", "rms", "iae"}
        The largest |error| of any joint (rad), the largest per-joint rms error (rad), or the integral of
        |error| over time summed over the joints (rad*s).
    seed : int, optional
        The sampler's seed; with one worker the trial sequence repeats.
    trial_timeout : float, optional
        s; a trial still running then is ended and infeasible (default: 20x the baseline's wall time).
    fmu_dir : str or os.PathLike
        Where our FMUs are built when needed.
    out : str or os.PathLike, optional
        Also write tune.csv, tune.json, tuned.toml and tune.png there (default: write nothing).
    progress : bool
        Show a progress bar on stderr.
    scheme : {"gauss_seidel", "jacobi"}, optional
        The master's scheme for the trials, whatever the scenario says (default: the scenario's).

    Returns
    -------
    TuneResult
        ``best`` and ``baseline`` (gains, objective), ``to_pandas()`` (the rows of tune.csv), ``plot()`` (a
        Figure), ``scenario`` (the tuned Scenario) and ``summary`` (tune.json's data). Ctrl-C ends the study
        and returns what it found so far, with ``interrupted`` True (KeyboardInterrupt only when no trial had
        finished).

    Raises
    ------
    ScenarioError
        A bad argument or ``[tune]`` key (the message names it), a missing extra; nothing was run.

    Examples
    --------
    >>> import orchestrator
    >>> r = orchestrator.tune(trials=20, stop_time=2.0, seed=1)         # doctest: +SKIP
    >>> r.best.gains["Kp[1]"], r.best.objective, r.baseline.objective    # doctest: +SKIP
    """
    from .tools.tune.command import check_timeout, require_optuna
    from .tools.tune.problem import prepare_study
    from .tools.tune.progress import TuneProgress
    from .tools.tune.result import TuneResult
    from .tools.tune.run import finish_study

    check_timeout(trial_timeout)
    require_optuna()
    problem = prepare_study(scenario, plant=plant, plant_interface=plant_interface, trials=trials,
                            stop_time=stop_time, objective=objective, seed=seed, fmu_dir=fmu_dir, scheme=scheme)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
                                or scheduler):
        raise ScenarioError(f"workers = {workers!r}: a number >= 1 of local workers, without a scheduler",
                            argument="workers")
    study, data = finish_study(problem, out, workers, scheduler, trial_timeout, fmu_dir,
                               TuneProgress(problem.trials, objective) if progress else None)
    return TuneResult(study, data)


def identify(log, scenario=None, *, plant=None, plant_interface=None, estimate=None, method="closed_loop",
             window=0.5, noise=None, validate=None, validate_scenario=None, workers=None, scheduler=None,
             fmu_dir=FMU_DIR, out=None, progress=False, scheme=None):
    """Fit plant parameters to a logged run, as ``delta-cosim identify`` does.

    Parameters
    ----------
    log : str or os.PathLike
        A CSV file: ``time`` (s), then the scenario's ``[metrics]`` measured and torque signals as results.csv
        names them (``plant.theta[1]``, ``controller.tau[1]``, ...); a results.csv of ``delta-cosim run`` is one.
    scenario : str, os.PathLike or None
        The scenario TOML file or a built-in scenario's name (default: the paper's star).
    plant, plant_interface : str, optional
        The plant FMU (a file or one of ours by name) and its interface, in place of the scenario's.
    estimate : dict
        {name: (LO, HI) or (LO, HI, START)}: the plant FMU's own parameter names (a vector name stands for its
        elements), inclusive bounds, in the parameter's unit.
    method : {"closed_loop", "replay"}
        Output error with the scenario's planner and controller, or the logged torques replayed on the plant
        alone over windows of ``window`` s restarted from the logged state.
    noise : dict, optional
        {"measured": rad, "torque": N*m}; default: estimated from the residuals.
    validate, validate_scenario : optional
        A second log, simulated with the estimates (in ``validate_scenario``, default the fit's).
    workers, scheduler : optional
        A LocalCluster of ``workers`` (default: the cores), or a running Dask scheduler's address.
    out : str or os.PathLike, optional
        Also write identify.json, identified.toml and the figures there.
    scheme : {"gauss_seidel", "jacobi"}, optional
        The master's scheme for the simulations, whatever the scenario says (default: the scenario's).

    Returns
    -------
    IdentifyResult
        ``estimates`` ({name: {"estimate", "stderr", "ci95", "ci99", "start", "bounds"}}), ``covariance``,
        ``names``, ``summary`` (identify.json's data), ``to_pandas()`` and ``plot()``.

    Raises
    ------
    ScenarioError
        A bad argument, a log without the columns the method needs or whose time does not increase, an unknown
        parameter name, LO >= HI, a START outside [LO, HI]; nothing was run.
    """
    from .tools.identify.problem import prepare_fit
    from .tools.identify.progress import FitProgress
    from .tools.identify.result import IdentifyResult
    from .tools.identify.run import finish_fit, prepare_validation
    from .tools.sweep.run import require_dask

    require_dask()
    if validate_scenario is not None and validate is None:
        raise ScenarioError("validate_scenario needs a validation log (validate)", argument="validate_scenario")
    problem = prepare_fit(log, scenario, plant=plant, plant_interface=plant_interface, estimate=estimate or {},
                          method=method, window=window, noise=noise, fmu_dir=fmu_dir, scheme=scheme)
    validation = prepare_validation(problem, validate, validate_scenario, plant, plant_interface, fmu_dir, scheme)
    fit, data = finish_fit(problem, out, workers, scheduler, validation, FitProgress() if progress else None)
    return IdentifyResult(fit, data)


class RowsObserver:
    """A callable ``f(rows)`` as an observer: each chunk as a list of rows, ``[time, value, ...]``, the values as
    recorded (Python floats, or the objects of a column of Strings or Binary)."""

    def __init__(self, f):
        self.f = f

    def start(self, names, steps, fmu_steps):
        pass

    def chunk(self, k, t, rows):
        self.f([[ti, *row] for ti, row in zip(t.tolist(), rows.tolist())])

    def finish(self, complete):
        pass


def read_results(path):
    """A saved run: its results file and metrics, as :func:`run` returns them.

    Parameters
    ----------
    path : str or pathlib.Path
        A run folder (``delta-cosim run``'s ``--out``: its results.parquet or results.csv, and metrics.json
        when there is one) or a results file itself.

    Returns
    -------
    Results
        ``time`` (s), ``names``, ``data`` and ``metrics`` (metrics.json's dict, empty without one), so that
        :meth:`Results.to_pandas` and :meth:`Results.plot` work on it. Floats are bit for bit what the run
        recorded. ``complete`` is False when the run stopped early (an error.txt beside it, whose first line
        is :attr:`Results.error`, or metrics.json's ``stopped_by`` names a signal).

    Raises
    ------
    ScenarioError
        No such file or folder, or not a results file (the message names it).

    Examples
    --------
    >>> r = orchestrator.read_results("out/run")                  # doctest: +SKIP
    >>> r.to_pandas()["plant.theta[1]"].max()                    # doctest: +SKIP
    """
    import json

    from .outputs.results_file import find_results, read_table
    from .results import Results

    file = find_results(path)
    names, time, data = read_table(file)
    folder = file.parent
    metrics = json.loads((folder / "metrics.json").read_text()) if (folder / "metrics.json").is_file() else {}
    error = (folder / "error.txt").read_text().splitlines()[0] if (folder / "error.txt").is_file() else ""
    stopped = metrics.get("stopped_by")
    return Results(list(names), time, data, complete=not error and not isinstance(stopped, str), error=error,
                   wall_time_s=float(metrics.get("wall_time_s", 0.0)), step_size_s=float(metrics.get("step_size_s", 0.0)),
                   rows_seen=len(time), last_time_s=float(time[-1]) if len(time) else float("nan"),
                   fmu_steps_s=dict(metrics.get("fmu_steps_s", {})), stopped_by=stopped, metrics=metrics)


def as_observer(observer):
    """``observer`` as the master takes it: an object with ``chunk`` as it is, a callable as a
    :class:`RowsObserver`; anything else is a TypeError."""
    if hasattr(observer, "chunk"):
        return observer
    if callable(observer):
        return RowsObserver(observer)
    raise TypeError(f"observers: {observer!r} is neither a callable f(rows) nor an observer object "
                    f"(start, chunk, finish)")
