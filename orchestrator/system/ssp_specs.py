"""A component of an SSP archive as the scenario's :class:`~orchestrator.system.scenario.FmuSpec`
(:func:`fmu_spec`): from its bindings, or, with our annotation (an archive ``delta-cosim export-ssp``
wrote), as the scenario gave it: which of our FMUs it is, its contract and port maps, its
``step_size_parameter`` and its parameter values; the values the export derived for other tools left out
(:func:`without_derived`)."""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from ..common.errors import ScenarioError
from .contracts import CONTRACTS
from .ports import parse_port, ports_for
from .scenario import BUILTIN_FMUS, FmuSpec
from .ssp_elements import NS, located
from .ssp_structure import Component


@dataclass
class _Described:
    """What :func:`orchestrator.system.ports.ports_for` needs of an FMU: its model description, by file."""

    path: Path
    name: str
    md: object

    def __post_init__(self):
        self.variables = {v.name: v for v in self.md.modelVariables}


def _annotated(el) -> dict:
    """{name: value} of the ``dc:Parameter`` children (the scenario's values, typed as the scenario gave them)."""
    out = {}
    for p in el.iterfind("dc:Parameter", NS):
        kind, text = p.get("type"), p.get("value", "")
        out[p.get("name")] = {"bool": lambda v: v == "true", "int": int, "float": float}.get(kind, str)(text)
    return out


def _written(value, port):
    """What export-ssp writes for a scenario value through ``port`` (as orchestrator.tools.ssp_export._values does)."""
    if isinstance(value, (bool, str)):
        return value
    if port is None or (port.scale == 1.0 and port.offset == 0.0 and port.contract == port.name):
        return float(value) if isinstance(value, float) else value
    return (float(value) - port.offset) / port.scale


def _same(a, b) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return a == b or (a != a and b != b)
    return a == b


def fmu_spec(comp: Component, file: str) -> FmuSpec:
    """The FmuSpec of a component: from its bindings, or, with our annotation, as the scenario gave it."""
    ours = comp.ours
    if ours is None:
        return FmuSpec(comp.name, str(comp.path), dict(comp.parameters), step_size=comp.step,
                       interface=comp.interface)
    where = located(file, ours)
    built_in, contract = ours.get("builtIn", ""), ours.get("contract", "")
    if built_in and built_in not in BUILTIN_FMUS:
        raise ScenarioError(f"{where} builtIn = {built_in!r} is none of our FMUs ({', '.join(BUILTIN_FMUS)})")
    if contract and contract not in CONTRACTS:
        raise ScenarioError(f"{where} contract = {contract!r}; known: {sorted(CONTRACTS)}")
    specs = {}
    for port in ours.iterfind("dc:Port", NS):
        variable = CONTRACTS.get(contract, {}).get(port.get("variable"))
        if variable is None:
            raise ScenarioError(f"{where}: dc:Port variable = {port.get('variable')!r} is not a variable of the "
                                f"{contract or 'missing'} contract")
        elements = list(port.iterfind("dc:Element", NS))
        table = {"names": [e.get("name") for e in elements]}
        if port.get("scale") is not None:
            table["scale"] = float(port.get("scale"))
        if elements and elements[0].get("offset") is not None:
            table["offset"] = [float(e.get("offset")) for e in elements]
        specs[variable.name] = parse_port(table, variable, where)
    ssp = ours.get("stepSizeParameter", "")
    spec = FmuSpec(comp.name, str(comp.path), {}, ssp, contract, comp.step, specs, comp.interface, None, built_in)
    by_fmu = {}
    if contract:
        ports = ports_for(_Described(comp.path, comp.name, comp.md), contract, specs, where)
        comp.ports = {p.name: p for p in ports}
        by_fmu = {p.name: p for p in ports}
    annotated = _annotated(ours)
    parameters = {}
    # the values as the scenario gave them, where the archive still holds what export-ssp wrote for them
    hidden = {p.name: p.contract for p in by_fmu.values()}
    for key, value in annotated.items():
        port = next((p for p in by_fmu.values() if p.contract == key), None)
        fmu_name = port.name if port is not None else key
        if fmu_name in comp.parameters and _same(comp.parameters[fmu_name], _written(value, port)):
            parameters[key] = value
    for fmu_name, value in comp.parameters.items():
        key = hidden.get(fmu_name, fmu_name)
        if key in parameters:
            continue
        port = by_fmu.get(fmu_name)
        if port is not None and not isinstance(value, (bool, str)) and not (port.scale == 1.0 and port.offset == 0.0):
            value = port.scale * value + port.offset
        parameters[key] = value
    return replace(spec, parameters=parameters)


def without_derived(spec: FmuSpec, initial) -> FmuSpec:
    """Leave out the values export-ssp derived for other tools: the step_size_parameter (the master sets it)
    and the targets of [[initial]] links (the links set them)."""
    from ..fmi.values import split_element

    targets = {b.split(".", 1)[1] for a, b in initial if b.split(".", 1)[0] == spec.name}
    kept = {k: v for k, v in spec.parameters.items()
            if k != spec.step_size_parameter and k not in targets and split_element(k)[0] not in targets}
    return replace(spec, parameters=kept)
