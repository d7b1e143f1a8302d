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
import zipfile
from dataclasses import dataclass
from pathlib import Path

from ..common.errors import FmuFileError, ScenarioError
from ..cosim.initialise import instantiate, leave_initialisation
from ..cosim.wiring import fmu_steps, instance_parameters, scalar_links, transformed_links, wire
from ..fmi.base import FmuError
from ..fmi.factory import open_fmu
from ..fmi.files import read_fmu_file
from ..system.documents import osp_only
from ..system.ports import MappedFmu, ports_for
from ..system.scenario import Scenario
from ..system.ssp_format import connection, port_named
from .ssp_xml import ssd_document, ssv_document, ssv_name, xml_bytes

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
    if scenario.sums:
        to, terms = next(iter(scenario.sums.items()))
        raise ScenarioError(f"{scenario.source}: {to} is fed the sum of {', '.join(terms)}; SSP 1.0 connections "
                            f"join one output to one input, and have no sum")
    what = osp_only(scenario)
    if what:
        raise ScenarioError(f"{scenario.source}: {what} is OSP's, and SSP 1.0 has no form for it")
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
        _, initial, _ = wire(scenario, fmus, steps)      # our master's checks of names and causalities
        links = scalar_links(fmus, scenario.connections)
        transformed = transformed_links(scenario, fmus)
        linked = _initial_values(scenario, fmus, steps, initial)
    sources = _archive_names(files)
    components = tuple(Component(spec.name, sources[spec.name], steps[spec.name],
                                 _values(scenario, spec, fmus[spec.name], ports[spec.name], steps[spec.name],
                                         {y: v for (ib, y), v in linked.items() if ib == spec.name}))
                       for spec in scenario.fmus)
    connections = [connection(ports, ia, x, ib, y, transformed.get((ia, x, ib, y))) for ia, x, ib, y in links]
    ssd = ssd_document(scenario, fmus, ports, components, connections, transformed)
    members = {"SystemStructure.ssd": xml_bytes(ssd)}
    members.update({ssv_name(c.name): xml_bytes(ssv_document(c.name, c.values)) for c in components if c.values})
    fmpy_values = _fmpy_values(fmus, components)
    members[SYSTEM_SSV] = xml_bytes(ssv_document("parameters", fmpy_values))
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
    every FMU a link starts from (and those its own initial inputs come from) is initialised as the master
    does it (:mod:`orchestrator.cosim.initialise`) and read."""
    needed = {ia for ia, *_ in initial}
    while True:
        more = needed | {ia for ia, x, ib, y in initial if ib in needed}
        if more == needed:
            break
        needed = more
    names = [s.name for s in scenario.fmus if s.name in needed]
    try:
        with contextlib.ExitStack() as stack:
            for name in names:
                stack.callback(fmus[name].close)
            instantiate(scenario, fmus, steps, names)
            for _ in leave_initialisation(fmus, initial, names):
                pass
            return {(ib, y): fmus[ia].get(x) for ia, x, ib, y in initial}
    except (FmuError, FmuFileError, TypeError) as exc:
        raise ScenarioError(f"{scenario.source}: the [[initial]] values could not be computed: {exc}") from None


def _values(scenario: Scenario, spec, fmu, ports: dict, step: float, linked: dict) -> dict:
    """{FMU variable: (SSV type, value)}: the parameters and initial values our master sets, in FMU units."""
    out = {}
    for key, value in {**instance_parameters(spec, step), **linked}.items():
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


# --- what fmpy can take ------------------------------------------------------------------------------------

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


# --- the archive --------------------------------------------------------------------------------------------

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
