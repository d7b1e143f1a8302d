"""Initialisation of a scenario's FMUs, in one home: used by the master and by the SSP export.

Each FMU is instantiated for the run [start_time, stop_time] (s): its structural parameters first (FMI 3.0,
set in configuration mode), then, in initialisation mode, the values the master sets in it (its
parameters and ``step_size_parameter``, :func:`orchestrator.cosim.wiring.instance_parameters`). Then the
FMUs leave initialisation one by one, each source of an ``[[initial]]`` link before its receiver
(:func:`orchestrator.cosim.wiring.initial_order`), the receiver getting the link's value first: the value
the source gives once it has left initialisation. The master (:func:`initialise`) runs this on every FMU;
the SSP export (:mod:`orchestrator.tools.ssp_export`) on the sources of the links, to write their values.
"""
from __future__ import annotations

from ..system.scenario import Scenario, ScenarioError
from .exchange import checked_reader
from .wiring import initial_order, instance_parameters


def instantiate(scenario: Scenario, fmus: dict, steps: dict, names=None) -> None:
    """Instantiate the FMUs ``fmus`` (instance -> FMU; only those in ``names``, if given), structural parameters
    first, and set their parameters (``steps``: each instance's communication step, s). A value that does not
    fit its variable: ScenarioError naming the parameter."""
    for spec in scenario.fmus:
        if names is not None and spec.name not in names:
            continue
        fmu = fmus[spec.name]
        params = instance_parameters(spec, steps[spec.name])
        for key, value in params.items():
            if fmu.variable(key).causality == "structuralParameter":
                fmu.structural[key] = value
        fmu.instantiate(scenario.start_time, scenario.stop_time)
        for key, value in params.items():
            try:
                fmu.set(key, value)
            except TypeError as exc:
                raise ScenarioError(f"{scenario.source}: [fmus.{spec.name}.parameters].{key}: {exc}") from None


def leave_initialisation(fmus: dict, initial: list, names: list):
    """Take the instantiated FMUs ``names`` out of initialisation, each source of an ``initial`` link
    (ia, x, ib, y) before its receiver, which is set to the source's value first; yields each instance's
    name once it has left."""
    for name in initial_order(names, initial):
        fmu = fmus[name]
        for ia, x, ib, y in initial:
            if ib == name:
                fmu.set(y, fmus[ia].get(x))
        fmu.exit_initialization()
        yield name


def initialise(scenario: Scenario, fmus: dict, members, initial, steps: dict) -> None:
    """The master's initialisation: instantiate every FMU and set its parameters, then leave initialisation in
    order, applying the initial links; each member (:class:`~orchestrator.cosim.wiring.WiredFmu`) gets its
    checked reader of every output as it leaves."""
    instantiate(scenario, fmus, steps)
    by_name = {m.fmu.name: m for m in members}
    for name in leave_initialisation(fmus, initial, list(by_name)):
        m = by_name[name]
        m.read_all = checked_reader(m, m.output_names)


def calculated_parameters(fmus: dict) -> dict:
    """Every calculated parameter of every FMU, read once initialisation is over: {"instance.name": value}."""
    return {f"{i}.{name}": fmu.get(name) for i, fmu in fmus.items()
            for name, v in fmu.variables.items() if v.causality == "calculatedParameter"}
