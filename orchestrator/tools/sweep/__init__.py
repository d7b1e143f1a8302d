"""Parameter sweeps on Dask: many co-simulations of one scenario, one fresh process each.

A sweep spec (TOML) names a scenario and the FMU parameters to vary, on a grid and by seeded random
samples (:mod:`.spec` says how). Each run is one co-simulation in a fresh Python process (``python -m
orchestrator.tools.sweep SCENARIO OUT``, :func:`run_main`), started and waited for by a
Dask task (:func:`run_task`): a run that fails, or an FMU that crashes its process,
cannot touch another run or the worker, and pythonfmu loads its library afresh in
every run. The FMU files travel as bytes (scattered once to every worker), and the
task writes them and the run's scenario into a temporary folder of its own, so the
workers need the package installed but not our filesystem.

Only :func:`run_sweep` imports Dask (the ``sweep`` extra); the runner and
everything else here do not.

The modules: :mod:`.spec` (the spec and its runs), :mod:`.checks` (the spec against the scenario's
FMUs), :mod:`.runs` (every run's scenario, prepared before the first starts), :mod:`.toml_writer`,
:mod:`.task` (one run: the Dask task and its process), :mod:`.table` (sweep.csv), :mod:`.plot`
(sweep.png), :mod:`.progress`, :mod:`.run` (the sweep on Dask) and :mod:`.command` (``delta-cosim
sweep``). Their public names are this package's too, each imported from its module when first used:
``delta-cosim`` imports only :mod:`.command` as it starts, and a run's process only :mod:`.task`.
"""
from importlib import import_module

_HOMES = {"check": "checks", "check_fmus": "checks",
          "PLOTTED": "plot", "sweep_plot": "plot",
          "SweepProgress": "progress",
          "CSV_NAME": "run", "PLOT_NAME": "run", "RUNS_DIR": "run", "SweepFailed": "run",
          "dask_client": "run", "default_workers": "run", "task_failure": "run", "require_dask": "run", "run_sweep": "run",
          "Prepared": "runs", "file_document": "runs", "prepare": "runs", "ship_files": "runs", "run_document": "runs",
          "RANDOM_KEYS": "spec", "SPEC_KEYS": "spec", "Choices": "spec", "Run": "spec", "SweepSpec": "spec",
          "Uniform": "spec", "expand": "spec",
          "SweepTable": "table", "flatten_metrics": "table",
          "RUNNER": "task", "crash": "task", "one_line": "task", "write_fmus": "task", "run_main": "task", "run_task": "task",
          "toml_text": "toml_writer"}
"""Each public name of the package: the module that holds it."""

__all__ = sorted(_HOMES)


def __getattr__(name: str):
    """``sweep.<name>``: the name from its module (:data:`_HOMES`), imported on first use."""
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{_HOMES[name]}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_HOMES))
