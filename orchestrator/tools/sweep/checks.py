"""A sweep spec checked against its scenario and the scenario's FMUs, before any run: every swept name is a
parameter of an FMU instance, every value fits its FMI type (:func:`check`), and every FMU file and the
parameters the scenario sets are ones the runs can use (:func:`check_fmus`)."""
from __future__ import annotations

import json
from pathlib import Path

from ...common.errors import ScenarioError
from .spec import Choices, SweepSpec, Uniform, is_number, split_name

_TYPES = {"Real": "a number", "Integer": "a whole number", "Enumeration": "a whole number",
          "Boolean": "true or false", "String": "a string"}


def _fits(kind: str, value) -> bool:
    if kind == "Real":
        return is_number(value)
    if kind in ("Integer", "Enumeration"):
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "Boolean":
        return isinstance(value, bool)
    return isinstance(value, str)


def _start_value(var):
    """A model variable's start value as Python (None when it has none)."""
    start = var.start
    if start is None:
        return None
    if var.type == "Real":
        return float(start)
    if var.type in ("Integer", "Enumeration"):
        return int(start)
    if var.type == "Boolean":
        return str(start).lower() in ("true", "1")
    return start


def check(spec: SweepSpec, scenario, fmu_files: dict) -> tuple:
    """Check every swept name and value against the scenario and its FMUs' model descriptions, before any run.

    ``fmu_files``: {instance: FMU path}. Returns ({name: the value a run that does not sweep it uses},
    {name: its FMI type}). Raises :class:`ScenarioError` naming the parameter.
    """
    from ...fmi.files import read_fmu_file

    instances = {s.name: s for s in scenario.fmus}
    variables, base, kinds = {}, {}, {}
    for name in spec.names:
        instance, parameter = split_name(name, spec.source)
        if instance not in instances:
            raise ScenarioError(f"{spec.source}: {name!r}: the scenario {scenario.source} has no FMU instance "
                                f"{instance!r} (it has {sorted(instances)})")
        if instance not in variables:
            md = read_fmu_file(fmu_files[instance], instances[instance].interface)[0]
            variables[instance] = {v.name: v for v in md.modelVariables}
        var = variables[instance].get(parameter)
        if var is None:
            raise ScenarioError(f"{spec.source}: {name!r}: the FMU of instance {instance!r} "
                                f"({Path(fmu_files[instance]).name}) has no variable {parameter!r}")
        if var.causality != "parameter":
            raise ScenarioError(f"{spec.source}: {name!r} is not a parameter of its FMU (causality "
                                f"{var.causality!r}); a sweep sets parameters only")
        table = "grid" if name in dict(spec.grid) else "random"
        law = dict(spec.grid).get(name) or dict(spec.random)[name]
        if isinstance(law, Uniform) and var.type != "Real":
            raise ScenarioError(f"{spec.source}: [random].{json.dumps(name)}: {{ low, high }} is for Real "
                                f"parameters; {name!r} is {var.type}: use {{ choices = [...] }}")
        values = law if isinstance(law, tuple) else law.values if isinstance(law, Choices) else ()
        for value in values:
            if not _fits(var.type, value):
                raise ScenarioError(f"{spec.source}: [{table}].{json.dumps(name)}: {value!r} does not fit the "
                                    f"{var.type} parameter {name!r} (give {_TYPES.get(var.type, 'a value')})")
        own = instances[instance].parameters
        base[name] = own[parameter] if parameter in own else _start_value(var)
        kinds[name] = var.type
    return base, kinds


def check_fmus(scenario, fmu_files: dict) -> None:
    """Before any run, rather than the same refusal in every run: each FMU file (``fmu_files``: {instance: path})
    is one this machine can use (:func:`orchestrator.fmi.files.read_fmu_file`: FmuFileError), and each parameter the
    scenario sets by the FMU variable's own name fits that variable's type (a boolean for a Real, inf for an
    Integer do not: ScenarioError naming the file, the key and the value). Names a port map translates are
    left to the runs."""
    from ...fmi.files import read_fmu_file
    from ...fmi.values import coerce

    for spec in scenario.fmus:
        variables = {v.name: v for v in read_fmu_file(fmu_files[spec.name], spec.interface)[0].modelVariables}
        for key, value in spec.parameters.items():
            var = variables.get(key)
            if var is not None and key.split("[", 1)[0] not in spec.ports:
                coerce(var.type, value, f"{scenario.source}: [fmus.{spec.name}.parameters].{key}")
