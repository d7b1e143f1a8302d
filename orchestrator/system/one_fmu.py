"""One FMU alone, as ``fmpy simulate`` runs it: a one-FMU scenario from the FMU's DefaultExperiment.

The instance is called ``m`` (columns ``m.<name>``, as in a scenario with ``[fmus.m]``).
Start time: the DefaultExperiment's ``startTime``, else 0; stop time: its ``stopTime``,
else start + 1 s; communication step: its ``stepSize``, else (stop - start) / 500. Each can
be overridden; an input file feeds the FMU's inputs (:mod:`orchestrator.system.inputs`). A NaN or infinite
output is recorded as fmpy records it (``non_finite = "record"``), with one note naming the first.
"""
from __future__ import annotations

from pathlib import Path

from .scenario import FmuSpec, InputSpec, Scenario, ScenarioError, check_times

INSTANCE = "m"
"""The instance name of a lone FMU."""


def fmu_scenario(path, interface: str = "", stop_time=None, step_size=None, tolerance=None,
                 input_file=None) -> Scenario:
    """The scenario that runs the FMU at ``path`` alone (times in s; ``tolerance``: relative, model
    exchange). Raises FmuFileError for an unusable file and ScenarioError for bad times or inputs."""
    from ..fmi.files import read_fmu_file

    path = Path(path)
    md, _ = read_fmu_file(path, interface)
    experiment = md.defaultExperiment
    start = float(experiment.startTime) if experiment is not None and experiment.startTime is not None else 0.0
    if stop_time is None:
        stop_time = float(experiment.stopTime) if experiment is not None and experiment.stopTime is not None \
            else start + 1.0
    if step_size is None:
        step_size = float(experiment.stepSize) if experiment is not None and experiment.stepSize is not None \
            else (stop_time - start) / 500
    source = str(path)
    check_times(start, stop_time, step_size, source)
    inputs = ()
    if input_file is not None:
        file = Path(input_file)
        if not file.is_file():
            raise ScenarioError(f"input file {input_file}: no such file")
        inputs = (InputSpec(str(file), INSTANCE),)
    spec = FmuSpec(INSTANCE, str(path.resolve()), interface=interface or "", tolerance=tolerance)
    return Scenario((spec,), (), (), start, float(stop_time), float(step_size), {}, source, inputs=inputs,
                    non_finite="record")
