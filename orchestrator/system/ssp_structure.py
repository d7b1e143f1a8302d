"""An SSP system's structure: its FMU components (:class:`Component`: the extracted file, the model
description, the connectors with their kinds, types and units, OSP's step hint, our annotation), its
connections output to input with the transformation each carries (:func:`read_connections`), and its
times (:func:`read_times`, s)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ..common.errors import ScenarioError
from .ports import unit_of
from .ssp_archive import archive_member, extract
from .ssp_elements import NS, OSP_FIXED_STEP, located, qname
from .ssp_format import connection, port_named
from .ssp_units import Units

FMU_TYPE = "application/x-fmu-sharedlibrary"

_INTERFACES = {"any": "", "CoSimulation": "co_simulation", "ModelExchange": "model_exchange"}
_CAUSAL_FROM = ("output", "calculatedParameter")


@dataclass
class Component:
    name: str
    el: object                   #: its ssd:Component element
    path: Path                   #: the extracted FMU file
    md: object
    interface: str
    connectors: dict             #: connector name -> (kind, SSP type, unit)
    step: float = None           #: its own step (s), or None
    ours: object = None          #: its dc:Component element, if any
    ports: dict = None           #: FMU variable name -> orchestrator.system.ports.Port (components with a contract)
    parameters: dict = None      #: FMU variable -> value, from the bindings


def read_component(archive, el, file: str) -> Component:
    """One FMU component: its file extracted, its model description, connectors, step and our annotation."""
    from ..common.errors import FmuFileError
    from ..fmi.files import read_fmu_file

    name = el.get("name")
    kind = el.get("type", FMU_TYPE)
    if kind != FMU_TYPE:
        what = "a nested system (an SSD or SSP as a component)" if "ssp" in kind else "not an FMU"
        raise ScenarioError(f"{located(file, el)} {name!r} has type = {kind!r}: {what}; the master runs FMUs "
                            f"({FMU_TYPE})")
    implementation = el.get("implementation", "any")
    if implementation not in _INTERFACES:
        raise ScenarioError(f"{located(file, el)} {name!r}: implementation = {implementation!r} is not run (only "
                            f"{', '.join(_INTERFACES)})")
    member = archive_member(archive, el.get("source"), file, el)
    if not member.lower().endswith(".fmu"):
        raise ScenarioError(f"{located(file, el)} {name!r}: source = {member!r} is not an FMU (.fmu)")
    path = extract(archive, member)
    interface = _INTERFACES[implementation]
    ours = el.find("ssd:Annotations/ssc:Annotation[@type='org.delta-cosim']/dc:Component", NS)
    if ours is not None and ours.get("interface"):
        interface = ours.get("interface")
    try:
        md, _ = read_fmu_file(path, interface)
    except FmuFileError as exc:
        raise ScenarioError(f"{located(file, el)} {name!r} ({member}): {exc.reason}") from None
    connectors = {}
    for c in el.iterfind("ssd:Connectors/ssd:Connector", NS):
        typed = next((t for t in c if isinstance(t.tag, str) and qname(t).startswith("ssc:")), None)
        connectors[c.get("name")] = (c.get("kind"), None if typed is None else qname(typed)[4:],
                                     None if typed is None else typed.get("unit"))
    hint = el.find("ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']/osp:StepSizeHint", NS)
    step = None
    if hint is not None:
        step = checked_number(hint.get("value"), f"{located(file, hint)} value", positive=True)
    return Component(name, el, path, md, interface, connectors, step, ours)


def checked_number(text, where: str, positive: bool = False) -> float:
    """``text`` as a finite number (> 0 if ``positive``); ScenarioError at ``where`` names the text otherwise."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ScenarioError(f"{where} = {text!r} must be a number") from None
    if not math.isfinite(value) or (positive and value <= 0):
        raise ScenarioError(f"{where} = {text!r} must be a finite number{' > 0' if positive else ''}")
    return value


def fmu_variable(comp: Component, name: str, where: str):
    for var in comp.md.modelVariables:
        if var.name == name:
            return var
    raise ScenarioError(f"{where}: FMU component {comp.name!r} ({comp.path.name}) has no variable {name!r}")


def connector_unit(comp: Component, name: str) -> str:
    """The unit of a connector: the SSD's, else the FMU variable's declared one ("" when none)."""
    declared = comp.connectors.get(name)
    if declared is not None and declared[2]:
        return declared[2]
    var = next((v for v in comp.md.modelVariables if v.name == name), None)
    return unit_of(var) if var is not None else ""


def read_connections(system, by_name: dict, units: Units, ours, file: str) -> tuple:
    """([(from, to)], {(from, to): (factor, offset)}): every ssd:Connection, output to input, in the master's
    terms (contract names through port maps), each with the transformation it carries (none: identity)."""
    annotated = {}
    if ours is not None:
        for t in ours.iterfind("dc:Transform", NS):
            annotated[t.get("from"), t.get("to")] = (float(t.get("factor")), float(t.get("offset")))
    pairs, transforms, fed = [], {}, {}
    for el in system.iterfind("ssd:Connections/ssd:Connection", NS):
        where = located(file, el)
        ends = []
        for side in ("start", "end"):
            element, connector = el.get(f"{side}Element"), el.get(f"{side}Connector")
            if element is None:
                raise ScenarioError(f"{where} connects the system's own connector {connector!r}: the master "
                                    f"connects components only")
            comp = by_name.get(element)
            if comp is None:
                raise ScenarioError(f"{where}: {side}Element = {element!r} is no FMU component of the system")
            var = fmu_variable(comp, connector, where)
            kind = comp.connectors.get(connector, (None,))[0] or var.causality
            ends.append((comp, connector, kind))
        if ends[0][2] not in _CAUSAL_FROM and ends[1][2] in _CAUSAL_FROM:
            ends.reverse()
        (a, x, ka), (b, y, kb) = ends
        if ka != "output" or kb != "input":
            raise ScenarioError(f"{where} joins {a.name}.{x} ({ka}) and {b.name}.{y} ({kb}): the master connects an "
                                f"output to an input")
        factor, offset = 1.0, 0.0
        real = a.connectors.get(x, (None, None))[1] in (None, "Real") and fmu_variable(a, x, where).type == "Real"
        if real and el.get("suppressUnitConversion", "false") not in ("true", "1"):
            factor, offset = units.conversion(connector_unit(a, x), connector_unit(b, y),
                                              f"{where} {a.name}.{x} -> {b.name}.{y}")
        t = el.find("ssc:LinearTransformation", NS)
        if t is not None:
            f = checked_number(t.get("factor", 1.0), f"{located(file, t)} factor")
            o = checked_number(t.get("offset", 0.0), f"{located(file, t)} offset")
            factor, offset = f * factor, f * offset + o
        pa, pb = port_named(a.ports or {}, x), port_named(b.ports or {}, y)
        source, target = f"{a.name}.{pa.contract}", f"{b.name}.{pb.contract}"
        if target in fed:
            raise ScenarioError(f"{where}: {b.name}.{y} is fed twice (also from {fed[target]})")
        fed[target] = f"{a.name}.{x}"
        ports = {a.name: {pa.contract: pa}}
        ports.setdefault(b.name, {})[pb.contract] = pb

        def written(transform=None):     # what export-ssp writes for this link (ssp_format.connection)
            return connection(ports, a.name, pa.contract, b.name, pb.contract, transform)[4] or (1.0, 0.0)
        if (factor, offset) != written():
            transform = annotated.get((source, target))
            if transform is None or written(transform) != (factor, offset):
                # the master's terms: B = s_b * (g * (A - o_a) / s_a + c) + o_b
                big = pb.scale * factor / pa.scale
                transform = big, pb.scale * offset + pb.offset - big * pa.offset
            if transform != (1.0, 0.0):
                transforms[source, target] = transform
        pairs.append((source, target))
    return pairs, transforms


def read_times(root, components, ours, stop_time, file: str) -> tuple:
    """(start, stop, base step) in s (module docstring)."""
    experiment = root.find("ssd:DefaultExperiment", NS)
    start = 0.0 if experiment is None or experiment.get("startTime") is None else \
        checked_number(experiment.get("startTime"), f"{located(file, experiment)} startTime")
    if stop_time is not None:
        stop = float(stop_time)
    elif experiment is not None and experiment.get("stopTime") is not None:
        stop = checked_number(experiment.get("stopTime"), f"{located(file, experiment)} stopTime")
    else:
        raise ScenarioError(f"{file}: no ssd:DefaultExperiment stopTime: give stop_time", argument="stop_time")
    step = None
    if ours is not None and ours.get("stepSize") is not None:
        step = checked_number(ours.get("stepSize"), f"{located(file, ours)} stepSize", positive=True)
    algorithm = None if experiment is None else experiment.find(OSP_FIXED_STEP, NS)
    if step is None and algorithm is not None:
        step = checked_number(algorithm.get("baseStepSize"), f"{located(file, algorithm)} baseStepSize", positive=True)
    if step is None:
        own = [c.step for c in components if c.step is not None]
        if not own:     # SSP 1.0 has no step of its own: last, what the FMUs' DefaultExperiments suggest
            own = [float(c.md.defaultExperiment.stepSize) for c in components
                   if c.md.defaultExperiment is not None and c.md.defaultExperiment.stepSize is not None]
        if not own:
            raise ScenarioError(f"{file}: no step size: neither our annotation, nor OSP's FixedStepAlgorithm "
                                f"baseStepSize, nor a component's StepSizeHint, nor an FMU's DefaultExperiment "
                                f"gives one")
        step = min(own)
    return start, stop, step
