"""SSP 1.0 export: a scenario as one archive that other FMI masters run unchanged.

:func:`export_ssp` writes ``FILE.ssp``, a zip holding::

    SystemStructure.ssd         components, connectors (with units), connections, steps
    resources/<FMU>.fmu         each FMU file the scenario uses, once
    resources/<instance>.ssv    the values our master sets in that instance, bound to its component
    resources/parameters.ssv    the same values for the whole system ("instance.variable"), for fmpy

What the scenario carries becomes SSP:

* parameters (``[fmus.x.parameters]``, ``step_size_parameter`` with the FMU's own step)
  and ``[[initial]]`` links become SSV values, typed as the FMU's model description
  declares them. A link's value is what our master passes: its source FMUs are
  instantiated here, given their parameters, taken out of initialisation and read (the
  plant's theta0 is the scenario's own planner's first point). Each component binds its
  file with ``<ssd:ParameterBinding source="resources/<instance>.ssv"/>``, the form
  libcosim reads (its parser, ``ssp_parser.cpp``, also takes inline
  ``ssd:ParameterValues``);
* port maps (:mod:`orchestrator.system.ports`) become connections to the FMU's own variable
  names with an ``ssc:LinearTransformation`` (target = factor * source + offset) where the
  units or a scale and offset differ; parameters and initial values are converted;
* a connection's own linear transformation (``[[connections]] factor``, ``offset``) is
  folded into the same ``ssc:LinearTransformation``; where the two connectors' units
  differ, the connection says ``suppressUnitConversion="true"``: the transformation already
  converts (SSP 1.0 would otherwise convert the units as well, before the transformation);
* the master step is the DefaultExperiment's OSP ``FixedStepAlgorithm baseStepSize``
  (libcosim crashes without a step); each component's own step is an OSP
  ``StepSizeHint``, which libcosim turns into its step-size decimation factor;
* what SSP cannot say goes into annotations of our own (``type="org.delta-cosim"``, namespace
  :data:`orchestrator.system.ssp_format.DC`), which other tools ignore as SSP requires: at the top level (``dc:Scenario``) the
  base step, the scheme and loop settings, the ``[[initial]]`` links and ``[metrics]``; in
  each component (``dc:Component``) which of our FMUs it is, its contract, port maps,
  ``step_size_parameter`` and the parameters as the scenario gives them (names and SI).
  :mod:`orchestrator.system.ssp_read` reads them back, so that ``delta-cosim run`` on the archive
  gives the scenario's results to the last bit.

Refused with a :class:`~orchestrator.common.errors.ScenarioError` naming the instance: a Model
Exchange FMU or one without co-simulation, an FMI 3.0 FMU (libcosim and fmpy.ssp run FMI
1.0/2.0 co-simulation FMUs only), an Enumeration parameter, and whatever our master refuses
(steps that are not whole multiples, unknown names, wrong causalities).

fmpy 0.3.32's ``fmpy.ssp.simulate_ssp`` reads neither the bindings nor the
DefaultExperiment, applies no transformation and runs every FMU at one step; it takes
parameter values only as ``parameter_set=`` (:func:`fmpy_call` gives the line). What an
archive asks of it that it cannot do is listed in :attr:`Export.fmpy_limits`.
"""
from __future__ import annotations

import contextlib
import math
import os
import re
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

from ..system.contracts import CONTRACTS, SI_UNITS
from ..common.errors import ScenarioError
from ..common.errors import FmuFileError
from ..fmi.base import FmuError
from ..fmi.factory import open_fmu
from ..fmi.files import read_fmu_file
from ..cosim.master import _initial_order, _pairs, _parameters, _transformed_links, _wire, fmu_steps
from ..system.ports import MappedFmu, ports_for, unit_of
from ..system.scenario import Scenario
from ..system.ssp_format import NAMESPACES, OSP, OURS, connection, port_named

SYSTEM_SSV = "resources/parameters.ssv"
_SSV_TYPES = ("Real", "Integer", "Boolean", "String")


@dataclass(frozen=True)
class Component:
    """One instance as exported."""

    name: str
    source: str                  #: the FMU's path inside the archive
    step: float                  #: its communication step, s
    values: dict                 #: FMU variable name -> (SSV type, value), in FMU units


@dataclass(frozen=True)
class Export:
    """What :func:`export_ssp` wrote."""

    path: Path
    components: tuple            #: Component
    connections: int             #: scalar connections
    transformations: int         #: of which with a LinearTransformation
    start_time: float            #: s
    stop_time: float             #: s
    step_size: float             #: the base step, s
    fmpy_limits: tuple           #: what fmpy.ssp 0.3.32 cannot do with this archive (empty: it runs it)


def export_ssp(scenario: Scenario, fmu_paths: dict, out) -> Export:
    """Write ``scenario`` as an SSP 1.0 archive at ``out`` (a ``.ssp`` file). ``fmu_paths`` maps built-in
    FMU names to files. Raises ScenarioError naming what cannot be exported."""
    out = Path(out)
    if out.suffix != ".ssp":
        raise ScenarioError(f"out {out}: the archive's name must end in .ssp (libcosim tells an archive from "
                            f"a folder by it)", argument="out")
    with contextlib.ExitStack() as stack:
        files = {spec.name: _fmu_file(scenario, spec, fmu_paths) for spec in scenario.fmus}
        fmus, ports = {}, {}
        for spec in scenario.fmus:
            fmu = stack.enter_context(open_fmu(files[spec.name], spec.name, "co_simulation"))
            fmus[spec.name], ports[spec.name] = _mapped(scenario, spec, fmu)
        steps = fmu_steps(scenario, fmus)
        _, initial, _ = _wire(scenario, fmus, steps)      # our master's checks of names and causalities
        links = _pairs(fmus, scenario.connections)
        transformed = _transformed_links(scenario, fmus)
        linked = _initial_values(scenario, fmus, steps, initial)
    sources = _archive_names(files)
    components = tuple(Component(spec.name, sources[spec.name], steps[spec.name],
                                 _values(scenario, spec, fmus[spec.name], ports[spec.name], steps[spec.name],
                                         {y: v for (ib, y), v in linked.items() if ib == spec.name}))
                       for spec in scenario.fmus)
    connections = [connection(ports, ia, x, ib, y, transformed.get((ia, x, ib, y))) for ia, x, ib, y in links]
    members = {"SystemStructure.ssd": _xml(_ssd(scenario, fmus, ports, components, connections, transformed))}
    members.update({_ssv_name(c.name): _xml(_ssv(c.name, c.values)) for c in components if c.values})
    fmpy_values = _fmpy_values(fmus, components)
    members[SYSTEM_SSV] = _xml(_ssv("parameters", fmpy_values))
    _write(out, members, {sources[i]: files[i] for i in files})
    return Export(out, components, len(connections), sum(c[4] is not None for c in connections),
                  scenario.start_time, scenario.stop_time, scenario.step_size,
                  _fmpy_limits(scenario, components, connections, fmpy_values))


def fmpy_call(export: Export) -> str:
    """The one line that runs the archive in fmpy 0.3.32 with its parameter values (after
    ``from fmpy.ssp.simulation import simulate_ssp`` and ``from fmpy.ssp.ssd import read_ssv``)."""
    name = repr(str(export.path))
    return (f"simulate_ssp({name}, start_time={export.start_time!r}, stop_time={export.stop_time!r}, "
            f"step_size={export.step_size!r}, parameter_set=read_ssv({name}, resource={SYSTEM_SSV!r}))")


# --- reading the scenario's FMUs ---------------------------------------------------------------------------

def _fmu_file(scenario: Scenario, spec, fmu_paths: dict) -> Path:
    """The instance's FMU file, refused unless it is an FMI 2.0 co-simulation FMU."""
    where = f"{scenario.source}: [fmus.{spec.name}]"
    if spec.interface == "model_exchange":
        raise ScenarioError(f"{where}: interface = 'model_exchange' cannot be exported: libcosim runs "
                            f"co-simulation FMUs only (use the FMU's co-simulation interface, if it has one)")
    path = Path(fmu_paths.get(spec.fmu, spec.fmu))
    md, _ = read_fmu_file(path, spec.interface)
    if md.coSimulation is None:
        raise ScenarioError(f"{where}: {path.name} is a Model Exchange FMU only and cannot be exported: libcosim "
                            f"runs co-simulation FMUs only")
    if not md.fmiVersion.startswith("2"):
        raise ScenarioError(f"{where}: {path.name} is an FMI {md.fmiVersion} FMU and cannot be exported: libcosim "
                            f"and fmpy.ssp run FMI 1.0 and 2.0 FMUs only")
    return path


def _mapped(scenario: Scenario, spec, fmu):
    """(the FMU as our master sees it, {contract element: Port}) through the instance's port maps."""
    if not spec.contract:
        return fmu, {}
    ports = ports_for(fmu, spec.contract, spec.ports, f"{scenario.source}: [fmus.{spec.name}]")
    seen = fmu if all(p.identity for p in ports) else MappedFmu(fmu, ports)
    return seen, {p.contract: p for p in ports}


def _initial_values(scenario: Scenario, fmus: dict, steps: dict, initial) -> dict:
    """{(target instance, variable): value in SI} of the ``[[initial]]`` links, as our master passes them:
    every FMU a link starts from (and those its own initial inputs come from) is instantiated, given its
    parameters and its initial inputs, taken out of initialisation and read."""
    needed = {ia for ia, *_ in initial}
    while True:
        more = needed | {ia for ia, x, ib, y in initial if ib in needed}
        if more == needed:
            break
        needed = more
    got, values = {}, {}
    try:
        with contextlib.ExitStack() as stack:
            for name in _initial_order([s.name for s in scenario.fmus], initial):
                spec = scenario.fmu(name)
                if spec.name not in needed:
                    continue
                fmu = fmus[spec.name]
                stack.callback(fmu.close)
                fmu.instantiate(scenario.start_time, scenario.stop_time)
                for key, value in _parameters(spec, steps[spec.name]).items():
                    fmu.set(key, value)
                for ia, x, ib, y in initial:
                    if ib == spec.name:
                        fmu.set(y, got[ia, x])
                fmu.exit_initialization()
                for ia, x, ib, y in initial:
                    if ia == spec.name:
                        got[ia, x] = fmu.get(x)
    except (FmuError, FmuFileError, TypeError) as exc:
        raise ScenarioError(f"{scenario.source}: the [[initial]] values could not be computed: {exc}") from None
    for ia, x, ib, y in initial:
        values[ib, y] = got[ia, x]
    return values


def _values(scenario: Scenario, spec, fmu, ports: dict, step: float, linked: dict) -> dict:
    """{FMU variable: (SSV type, value)}: the parameters and initial values our master sets, in FMU units."""
    out = {}
    for key, value in {**_parameters(spec, step), **linked}.items():
        p = port_named(ports, key)
        var = fmu.variable(key)
        kind = var.type
        where = f"{scenario.source}: [fmus.{spec.name}] {key}"
        if kind not in _SSV_TYPES:
            raise ScenarioError(f"{where} is an {kind} variable, which cannot be exported (libcosim reads "
                                f"{', '.join(_SSV_TYPES)})")
        if kind == "Real":
            if isinstance(value, (bool, str)):
                raise ScenarioError(f"{where} is a Real, got {value!r}")
            value = float(value) if p.identity else (float(value) - p.offset) / p.scale
            if not math.isfinite(value):     # libcosim: 'conversion of data to type "double" failed'
                raise ScenarioError(f"{where} = {value!r}: libcosim reads finite numbers only")
        elif kind == "Integer" and (isinstance(value, (bool, str)) or int(value) != value):
            raise ScenarioError(f"{where} is an Integer, got {value!r}")
        elif kind == "Boolean" and not isinstance(value, bool):
            raise ScenarioError(f"{where} is a Boolean, got {value!r}")
        elif kind == "String" and not isinstance(value, str):
            raise ScenarioError(f"{where} is a String, got {value!r}")
        out[p.name] = (kind, int(value) if kind == "Integer" else value)
    return out


def _archive_names(files: dict) -> dict:
    """instance -> ``resources/<file>.fmu`` in the archive: one copy per FMU file, distinct names."""
    names, by_file = {}, {}
    for instance, path in files.items():
        key = Path(path).resolve()
        if key not in by_file:
            stem, n = Path(path).stem, 1
            name = f"resources/{stem}.fmu"
            while name in by_file.values():
                n += 1
                name = f"resources/{stem}_{n}.fmu"
            by_file[key] = name
        names[instance] = by_file[key]
    return names


def _ssv_name(instance: str) -> str:
    return f"resources/{re.sub(r'[^A-Za-z0-9_.-]', '_', instance)}.ssv"


# --- the XML -----------------------------------------------------------------------------------------------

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


def _ssd(scenario: Scenario, fmus: dict, ports: dict, components, connections, transformed: dict) -> ET.Element:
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
                type="application/x-ssp-parameter-set", source=_ssv_name(comp.name))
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
    """``dc:Scenario``: the base step, the scheme and loop settings, the [[initial]] links, [metrics] and the
    connections' own transformations (scalar links, in the master's terms; the SSD's LinearTransformation
    holds them folded with the port maps)."""
    attrs = {"version": "1", "stepSize": _number(scenario.step_size), "scheme": scenario.scheme}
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


def _ssv(name: str, values: dict) -> ET.Element:
    """An SSV parameter set: {name: (type, value)}."""
    root = _el(None, "ssv:ParameterSet", **{"xmlns:ssv": NAMESPACES["ssv"]}, version="1.0", name=name)
    parameters = _el(root, "ssv:Parameters")
    for key, (kind, value) in values.items():
        text = _number(value) if kind == "Real" else ("true" if value else "false") if kind == "Boolean" \
            else str(value)
        _el(_el(parameters, "ssv:Parameter", name=key), f"ssv:{kind}", value=text)
    return root


def _fmpy_values(fmus: dict, components) -> dict:
    """{"instance.variable": (type, value)} for fmpy's ``parameter_set=``. fmpy 0.3.32 cannot set a String
    ("Unsupported type") and sets every Boolean to true: those equal to the FMU's start value change
    nothing and are left out; any other is kept, so that fmpy fails or the limit is listed."""
    out = {}
    for comp in components:
        start = {v.name: v.start for v in fmus[comp.name].md.modelVariables}
        for key, (kind, value) in comp.values.items():
            if kind == "String" and start.get(key) == value:
                continue
            if kind == "Boolean" and str(start.get(key)).lower() == str(value).lower():
                continue
            out[f"{comp.name}.{key}"] = (kind, value)
    return out


def _fmpy_limits(scenario: Scenario, components, connections, fmpy_values: dict) -> tuple:
    """What fmpy.ssp.simulate_ssp 0.3.32 (fmpy/ssp/simulation.py) cannot do with this archive
    (``fmpy_values``: what :func:`_fmpy_values` gives it)."""
    limits = []
    if any(c[4] is not None for c in connections):
        limits.append("it applies no LinearTransformation (units and port maps): values cross unconverted")
    rates = {c.name: c.step for c in components if c.step != scenario.step_size}
    if rates:
        limits.append("it runs every FMU at one step, ignoring the StepSizeHint of "
                      + ", ".join(f"{n} ({s!r} s)" for n, s in rates.items()))
    for name, (kind, value) in fmpy_values.items():
        if kind == "String":
            limits.append(f"it cannot set the String {name} = {value!r} (it raises 'Unsupported type: String')")
        elif kind == "Boolean" and not value:
            limits.append(f"it sets the Boolean {name} to true, not false")
    names = [c.name for c in components]
    for a in names:
        for b in names:
            if a != b and b.startswith(a):
                limits.append(f"it gives {a!r} the parameters of {b!r} too (it matches instance names by prefix)")
    return tuple(limits)


def _xml(root: ET.Element) -> bytes:
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _write(out: Path, members: dict, fmu_files: dict) -> None:
    """The archive (``members``: name -> bytes; ``fmu_files``: name -> FMU file), whole or not at all."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f"{out.name}.tmp{os.getpid()}")
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            for name, data in members.items():
                z.writestr(name, data)
            for name, path in fmu_files.items():
                z.write(path, name)
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            tmp.unlink()
