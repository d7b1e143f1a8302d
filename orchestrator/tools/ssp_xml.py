"""The XML of an SSP 1.0 archive: SystemStructure.ssd and the SSV parameter sets, as bytes.

:mod:`orchestrator.tools.ssp_export` says what goes in (and why); here is how it is written: the
components with their connectors (and units), parameter bindings and step hints (OSP
``StepSizeHint``), the connections with their ``ssc:LinearTransformation``, the unit table, the
DefaultExperiment with the master step (OSP ``FixedStepAlgorithm``), and our own annotations
(``dc:Scenario``, ``dc:Component``, read back by :mod:`orchestrator.system.ssp_read`). Numbers are
written with ``repr``, so that they read back to the last bit.
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

from ..system.contracts import CONTRACTS, SI_UNITS
from ..system.ports import unit_of
from ..system.scenario import Scenario
from ..system.ssp_format import NAMESPACES, OSP, OURS, port_named


def ssv_name(instance: str) -> str:
    """The archive's name of the instance's SSV file: ``resources/<instance>.ssv``, unsafe characters as ``_``."""
    return f"resources/{re.sub(r'[^A-Za-z0-9_.-]', '_', instance)}.ssv"


def xml_bytes(root: ET.Element) -> bytes:
    """The document ``root`` as UTF-8 bytes, indented, with its XML declaration."""
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _el(parent, tag: str, **attrib) -> ET.Element:
    """A new element (under ``parent``, if given); attributes that are None are left out."""
    attrib = {k: v for k, v in attrib.items() if v is not None}
    return ET.Element(tag, attrib) if parent is None else ET.SubElement(parent, tag, attrib)


def _number(value: float) -> str:
    return repr(float(value))


def _connector_units(scenario: Scenario, fmus: dict, ports: dict) -> dict:
    """{(instance, FMU variable): unit name}: the unit the FMU declares, else its contract's SI unit."""
    units = {}
    for spec in scenario.fmus:
        for variable in CONTRACTS.get(spec.contract, {}).values():
            for element in variable.elements:
                units[spec.name, port_named(ports[spec.name], element).name] = variable.unit
        for var in fmus[spec.name].md.modelVariables:
            if unit_of(var):
                units[spec.name, var.name] = unit_of(var)
    return units


def _unit_definitions(fmus: dict, used: set) -> dict:
    """{unit name: {BaseUnit attribute: text}} for every unit a connector uses."""
    defs = {}
    for fmu in fmus.values():
        for unit in getattr(fmu.md, "unitDefinitions", None) or []:
            if unit.name in used and unit.name not in defs and unit.baseUnit is not None:
                base = unit.baseUnit
                attrs = {k: str(getattr(base, k)) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
                         if getattr(base, k, 0)}
                attrs.update(factor=_number(base.factor), offset=_number(base.offset))
                defs[unit.name] = attrs
    for name in sorted(used - set(defs)):
        if name in SI_UNITS:
            defs[name] = {k: str(v) for k, v in SI_UNITS[name].items()}
    return defs


def ssd_document(scenario: Scenario, fmus: dict, ports: dict, components, connections,
                 transformed: dict) -> ET.Element:
    """SystemStructure.ssd: ``components`` (:class:`orchestrator.tools.ssp_export.Component`) with their
    connectors, bindings and step hints, ``connections`` ((a, x, b, y, (factor, offset) or None), in the FMUs'
    own names), the unit table, the DefaultExperiment and our annotations (``transformed``: the connections'
    own transformations, scalar links in the master's terms)."""
    root = _el(None, "ssd:SystemStructureDescription", **{f"xmlns:{k}": v for k, v in NAMESPACES.items()},
               name=Path(scenario.source).stem, version="1.0")
    system = _el(root, "ssd:System", name=Path(scenario.source).stem,
                 description=f"exported by delta-cosim from {Path(scenario.source).name}")
    elements = _el(system, "ssd:Elements")
    units = _connector_units(scenario, fmus, ports)
    inputs = {(ib, y) for _, _, ib, y, _ in connections}
    used = set()
    for comp in components:
        fmu = fmus[comp.name]
        element = _el(elements, "ssd:Component", name=comp.name, source=comp.source,
                      type="application/x-fmu-sharedlibrary")
        connectors = _el(element, "ssd:Connectors")
        for var in fmu.md.modelVariables:
            if var.causality == "output" or (var.causality == "input" and (comp.name, var.name) in inputs):
                unit = units.get((comp.name, var.name)) if var.type == "Real" else None
                used.add(unit)
                _el(_el(connectors, "ssd:Connector", name=var.name, kind=var.causality), f"ssc:{var.type}", unit=unit)
        if comp.values:
            _el(_el(element, "ssd:ParameterBindings"), "ssd:ParameterBinding",
                type="application/x-ssp-parameter-set", source=ssv_name(comp.name))
        annotations = _el(element, "ssd:Annotations")
        hint = _el(annotations, "ssc:Annotation", type=OSP)      # first: libcosim reads this one
        _el(hint, "osp:StepSizeHint", value=_number(comp.step))
        _component_annotation(_el(annotations, "ssc:Annotation", type=OURS), scenario.fmu(comp.name))
    wires = _el(system, "ssd:Connections")
    for a, x, b, y, transform in connections:
        differ = units.get((a, x)) != units.get((b, y))     # the transformation converts; SSP must not again
        wire = _el(wires, "ssd:Connection", startElement=a, startConnector=x, endElement=b, endConnector=y,
                   suppressUnitConversion="true" if differ else None)
        if transform is not None:
            _el(wire, "ssc:LinearTransformation", factor=_number(transform[0]), offset=_number(transform[1]))
    used.discard(None)
    defined = _unit_definitions(fmus, used)
    if defined:
        table = _el(root, "ssd:Units")
        for name, attrs in defined.items():
            _el(_el(table, "ssc:Unit", name=name), "ssc:BaseUnit", **attrs)
    experiment = _el(root, "ssd:DefaultExperiment", startTime=_number(scenario.start_time),
                     stopTime=_number(scenario.stop_time))
    algorithm = _el(_el(_el(experiment, "ssd:Annotations"), "ssc:Annotation", type=OSP), "osp:Algorithm")
    _el(algorithm, "osp:FixedStepAlgorithm", baseStepSize=_number(scenario.step_size))
    _scenario_annotation(_el(_el(root, "ssd:Annotations"), "ssc:Annotation", type=OURS), scenario, transformed)
    return root


# --- our annotations: what SSP cannot say (read back by orchestrator.system.ssp_read) -----------------------------------

def _text(value) -> tuple:
    """(type, text) of a scenario value: "bool", "int", "float" or "str"."""
    if isinstance(value, bool):
        return "bool", "true" if value else "false"
    if isinstance(value, int):
        return "int", str(value)
    if isinstance(value, float):
        return "float", repr(value)
    return "str", str(value)


def _scenario_annotation(parent, scenario: Scenario, transformed: dict) -> None:
    """``dc:Scenario``: the base step, the scheme, what a non-finite output does, the loop settings, the
    [[initial]] links, [metrics] and the connections' own transformations (scalar links, in the master's terms;
    the SSD's LinearTransformation holds them folded with the port maps)."""
    attrs = {"version": "1", "stepSize": _number(scenario.step_size), "scheme": scenario.scheme,
             "nonFinite": scenario.non_finite}
    if scenario.loop_tolerance is not None:
        attrs["loopTolerance"] = _number(scenario.loop_tolerance)
    if scenario.loop_iterations is not None:
        attrs["loopIterations"] = str(scenario.loop_iterations)
    root = _el(parent, "dc:Scenario", **attrs)
    for a, b in scenario.initial:
        _el(root, "dc:Initial", **{"from": a, "to": b})
    for (ia, x, ib, y), (factor, offset) in transformed.items():
        _el(root, "dc:Transform", **{"from": f"{ia}.{x}", "to": f"{ib}.{y}"}, factor=_number(factor),
            offset=_number(offset))
    for key, value in scenario.metrics.items():
        if isinstance(value, str):
            _el(root, "dc:Metric", name=key, signal=value)
        else:
            metric = _el(root, "dc:Metric", name=key)
            for signal in value:
                _el(metric, "dc:Signal", name=signal)


def _component_annotation(parent, spec) -> None:
    """``dc:Component``: which of our FMUs the instance is, its contract, port maps, step_size_parameter,
    interface and parameters as the scenario gives them (contract names, SI, the scenario's types)."""
    root = _el(parent, "dc:Component", builtIn=spec.model or None, contract=spec.contract or None,
               stepSizeParameter=spec.step_size_parameter or None, interface=spec.interface or None)
    for variable, port in spec.ports.items():
        element = _el(root, "dc:Port", variable=variable, scale=None if port.scale is None else _number(port.scale))
        for i, name in enumerate(port.names):
            _el(element, "dc:Element", name=name, offset=None if port.offset is None else _number(port.offset[i]))
    for key, value in spec.parameters.items():
        kind, text = _text(value)
        _el(root, "dc:Parameter", name=key, type=kind, value=text)


def ssv_document(name: str, values: dict) -> ET.Element:
    """An SSV parameter set: {name: (type, value)}."""
    root = _el(None, "ssv:ParameterSet", **{"xmlns:ssv": NAMESPACES["ssv"]}, version="1.0", name=name)
    parameters = _el(root, "ssv:Parameters")
    for key, (kind, value) in values.items():
        text = _number(value) if kind == "Real" else ("true" if value else "false") if kind == "Boolean" \
            else str(value)
        _el(_el(parameters, "ssv:Parameter", name=key), f"ssv:{kind}", value=text)
    return root
