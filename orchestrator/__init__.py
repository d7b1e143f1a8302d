"""delta-cosim's FMI master, scenarios, metrics and plots, and the ``delta-cosim`` command line.

Loads FMUs by name with fmpy and connects them by variable name; it knows nothing of the robot's
equations. From Python::

    import orchestrator
    r = orchestrator.run()                                  # the paper's star; builds the FMUs it needs
    r = orchestrator.run("star_multibody", stop_time=2.0)   # a built-in scenario by name, a path, or a Scenario
    df = r.to_pandas()                                      # the columns of results.csv, "time" first
    fig = r.plot("plant.theta", "planner.theta_ref")        # a matplotlib Figure
    r.metrics["peak_tracking_error_rad"]                    # the dict that metrics.json holds
    t = orchestrator.tune("star_multibody", trials=40, stop_time=3.0)   # PID gains by co-simulation, on Dask
    t.best.gains, t.best.objective, t.baseline.objective

The names below load on first use (PEP 562), so that importing the package, as the command line does,
imports neither numpy nor fmpy nor matplotlib.
"""

__all__ = ["run", "tune", "identify", "read_results", "load_scenario", "builtin_scenarios", "Results", "Scenario", "ScenarioError",
           "InitialisationError", "FmuFileError", "CosimError"]

_HOMES = {"run": "api", "tune": "api", "identify": "api", "read_results": "api", "load_scenario": "api", "builtin_scenarios": "api", "Results": "results",
          "Scenario": "system.scenario", "ScenarioError": "common.errors", "InitialisationError": "common.errors",
          "FmuFileError": "common.errors", "CosimError": "common.errors"}
"""Each public name's module, below this package."""


def __getattr__(name: str):
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
