"""Helpers shared by the three slave scripts (shipped inside each FMU).

Registration of vector and parameter variables with units in their
descriptions, the ModelStructure that pythonfmu leaves out (InitialUnknowns and
output dependencies), and checks that turn bad input into a logged FMI error.
"""
from __future__ import annotations

import math
from dataclasses import fields

from pythonfmu import Fmi2Causality, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from components.parameters import RobotParameters

_ROBOT_UNITS = {
    "la": ("active arm length", "m"), "lb": ("passive link length", "m"),
    "R": ("fixed-platform radius", "m"), "r": ("moving-platform radius", "m"),
    "m_p": ("moving-platform mass", "kg"), "m_b": ("active-arm mass", "kg"),
    "m_l": ("passive-link mass", "kg"), "I_m": ("motor inertia", "kg*m^2"),
    "m_c": ("spherical-joint mass", "kg"), "payload": ("payload mass", "kg"),
    "g": ("gravitational acceleration along -Z", "m/s^2"),
    "passive_link_split": ("lumping of a passive link: 'paper' (2/3 at the elbow) or 'uniform_rod' (1/2)", ""),
}


def register_vector(slave, name: str, causality, what: str, unit: str, on_set=None, read=None) -> list:
    """Register ``name[1..3]`` backed by the list attribute ``slave.<name>`` (FMI structured names).

    ``on_set()`` is called after an input or parameter element is set; ``read()``,
    if given, returns the list to read outputs from (computed on demand).
    """
    values = getattr(slave, name)
    source = read or (lambda: values)
    for i in range(len(values)):
        kwargs = dict(causality=causality, description=f"{what} {i + 1}, {unit}",
                      getter=lambda i=i: source()[i])
        if causality in (Fmi2Causality.input, Fmi2Causality.parameter):
            def setter(v, i=i):
                values[i] = v
                if on_set is not None:
                    on_set()
            kwargs["setter"] = setter
        if causality == Fmi2Causality.parameter:
            kwargs["variability"] = Fmi2Variability.fixed
        elif causality == Fmi2Causality.output:
            kwargs["initial"] = Fmi2Initial.calculated
        slave.register_variable(Real(f"{name}[{i + 1}]", **kwargs), nested=False)
    return values


def register_output(slave, name: str, what: str, unit: str) -> None:
    slave.register_variable(Real(name, causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                                 description=f"{what}, {unit}"))


def register_parameter(slave, name: str, what: str, unit: str = "") -> None:
    """A fixed parameter backed by ``slave.<name>``; its type follows the attribute's."""
    value = getattr(slave, name)
    kind = String if isinstance(value, str) else Integer if isinstance(value, int) else Real
    description = f"{what}, {unit}" if unit else what
    slave.register_variable(kind(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                 description=description))


def register_robot_parameters(slave) -> None:
    """The robot parameters of Table 1 as FMU parameters with their defaults."""
    defaults = RobotParameters()
    for f in fields(RobotParameters):
        value = getattr(defaults, f.name)
        setattr(slave, f.name, value if isinstance(value, str) else float(value))
        what, unit = _ROBOT_UNITS[f.name]
        register_parameter(slave, f.name, what, unit)


def robot_parameters(slave) -> RobotParameters:
    values = {f.name: getattr(slave, f.name) for f in fields(RobotParameters)}
    return RobotParameters(**{k: v if isinstance(v, str) else float(v) for k, v in values.items()})


def finish_model_description(root, feedthrough: dict):
    """Add InitialUnknowns and output dependencies to pythonfmu's modelDescription element.

    ``feedthrough`` maps an output name to the input names it depends on directly
    (missing or empty: no direct dependence).
    """
    variables = root.find("ModelVariables")
    index = {v.get("name"): str(i + 1) for i, v in enumerate(variables)}
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    initial = structure.makeelement("InitialUnknowns", {})
    for unknown in list(outputs) if outputs is not None else []:
        name = variables[int(unknown.get("index")) - 1].get("name")
        deps = feedthrough.get(name, ())
        unknown.set("dependencies", " ".join(index[d] for d in deps))
        if deps:
            unknown.set("dependenciesKind", " ".join("fixed" for _ in deps))
        initial.append(initial.makeelement("Unknown", {"index": unknown.get("index")}))
    if len(initial):
        structure.append(initial)
    return root


def check_finite(slave, names_values, time: float) -> bool:
    """Log an error naming the first non-finite input and return False (fmi2Discard)."""
    for name, value in names_values:
        if not math.isfinite(value):
            slave.log(f"{slave.modelName} '{slave.instance_name}': input {name} = {value!r} at t = {time:.6g} s "
                      f"is not finite", Fmi2Status.error)
            return False
    return True


def fail(slave, what: str, exc: Exception, time: float):
    """Raise a RuntimeError whose text says which FMU failed, what, why and when.

    pythonfmu reports an exception as fmi2Fatal with its repr in the log.
    """
    raise RuntimeError(f"{slave.modelName} '{slave.instance_name}' {what} at t = {time:.6g} s: {exc}") from exc
