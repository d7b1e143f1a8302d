"""SSP 1.0 in: ``delta-cosim run SYSTEM.ssp`` builds a scenario from an archive (:func:`read_ssp`).

What the archive says becomes the scenario:

* **components**: each ``ssd:Component`` of type ``application/x-fmu-sharedlibrary`` is an FMU
  instance named as the component, its FMU file extracted from the archive into a cache folder
  of our own (:func:`~orchestrator.system.ssp_archive.cache_folder`; one copy per content); ``implementation`` picks the interface;
* **connections**: output to input, whichever end the SSD names first; the value crosses with
  the unit conversion between the two connectors' units (unless ``suppressUnitConversion``) and
  then the ``ssc:LinearTransformation`` (target = factor * source + offset), both folded into
  one per-connection transformation that the master applies (``Scenario.transforms``);
* **parameters**: the ``ssv:ParameterSet``s bound to each component (``.ssv`` files and inline
  ``ssd:ParameterValues``) and to the system (hierarchical names ``component.variable``, or a
  binding ``prefix``), in document order, a later value replacing an earlier one; through an
  ``ssm:ParameterMapping`` (renaming, ``LinearTransformation`` on Reals, Boolean and Integer
  mappings) and with the unit conversion from the parameter's unit to the variable's;
* **steps**: each component's from OSP's ``StepSizeHint`` (which our export writes too); the base
  step from our annotation, else OSP's ``FixedStepAlgorithm baseStepSize``, else the smallest
  component step (else the smallest stepSize the FMUs' DefaultExperiments give: SSP 1.0 has no
  step of its own); the start and stop time from the ``ssd:DefaultExperiment`` (a given stop
  time replaces its ``stopTime``);
* **scheme**: our annotation's where it gives one; else an archive whose DefaultExperiment carries OSP's
  ``FixedStepAlgorithm`` runs under Jacobi, as libcosim runs it, and a note says so; else Gauss-Seidel.

An archive that ``delta-cosim export-ssp`` wrote carries annotations of our own
(``type="org.delta-cosim"``, :mod:`orchestrator.tools.ssp_export`): which of our FMUs each component
is, its contract, port maps, ``step_size_parameter`` and parameters as the scenario gave
them, the scheme, what a non-finite output does, loop settings, ``[[initial]]`` links and ``[metrics]``. They come back,
so the archive runs as the scenario it came from, to the last bit: the values the export
derived for other tools (each ``step_size_parameter``, the ``[[initial]]`` targets, the
port maps' conversions on the connections) are recognised and given back as what they
were. A value edited in the archive since wins over the annotation.

Refused before any FMU is loaded, naming the file, the element and its line
(:class:`~orchestrator.common.errors.ScenarioError`, exit 2): a nested system, a signal dictionary,
a connection to a system's own connector, a transformation that cannot be applied (an
enumeration mapping; a mapping transformation on a connection), a component that is not an
FMU, an element it does not know.

The SSD is read with fmpy's ``fmpy.ssp.ssd.read_ssd`` (fmpy 0.3.32) where it suffices:
schema validation, the components' names, sources and types, the connections' ends, the
parameter bindings with their values (``read_ssv``, bound files and inline sets) and the SSD's
unit definitions. It misses, and this module reads from the XML itself:

* the connections' ``ssc:LinearTransformation`` (``handle_system`` looks for it in the ssd
  namespace, where SSP 1.0 does not put it) and their ``suppressUnitConversion``;
* the connectors' types and units (``get_connectors`` keeps the name and kind only);
* the ``ssd:DefaultExperiment`` (start and stop time) and every annotation (OSP's steps, ours);
* a component's ``implementation``;
* an inline ``ssm:ParameterMapping`` (it makes an empty mapping) and the Boolean, Integer and
  Enumeration mapping transformations (``_get_transformation`` reads the linear one only);
* a parameter set's own ``ssv:Units``; and it ignores a binding's ``prefix`` and ``sourceBase``.
"""
from __future__ import annotations

import zipfile
from pathlib import Path

from ..common.errors import ScenarioError
from .scenario import NON_FINITE, SCHEMES, Scenario, check_times
from .ssp_elements import NS, OSP_FIXED_STEP, check_elements, located, qname
from .ssp_parameters import bind_parameters, check_binding
from .ssp_specs import fmu_spec, without_derived
from .ssp_structure import read_component, read_connections, read_times
from .ssp_units import Units

SSD_MEMBER = "SystemStructure.ssd"


def read_ssp(path, stop_time=None) -> Scenario:
    """The scenario an SSP 1.0 archive describes (module docstring). ``stop_time`` (s), if given, replaces the
    DefaultExperiment's. Raises ScenarioError naming the file and the element."""
    from lxml import etree

    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise ScenarioError(f"SSP archive not found: {path}")
    if not zipfile.is_zipfile(path):
        raise ScenarioError(f"{path}: not an SSP archive (not a zip file)")
    file = f"{path}: {SSD_MEMBER}"
    with zipfile.ZipFile(path) as archive:
        if SSD_MEMBER not in archive.namelist():
            raise ScenarioError(f"{path}: not an SSP archive (it holds no {SSD_MEMBER})")
        try:
            root = etree.fromstring(archive.read(SSD_MEMBER))
        except etree.XMLSyntaxError as exc:
            raise ScenarioError(f"{file}: not valid XML: {exc}") from None
        if qname(root) != "ssd:SystemStructureDescription":
            raise ScenarioError(f"{file}: the root element is <{qname(root)}>, not SSP 1.0's "
                                f"<ssd:SystemStructureDescription> ({NS['ssd']})")
        check_elements(root, file)
        bound = [doc for binding in root.iterfind(".//ssd:ParameterBinding", NS)
                 for doc in check_binding(archive, binding, path, file, etree)]
        ssd = _fmpy_ssd(path)
        units = Units()
        for unit in ssd.units:
            units.add(unit.name, {k: getattr(unit, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd")},
                      unit.factor, unit.offset)
        for doc in [root] + bound:          # parameter sets' own units (fmpy does not read them)
            for units_el in doc.iterfind(".//ssv:Units", NS):
                units.add_xml(units_el)
        system = root.find("ssd:System", NS)
        components = [read_component(archive, el, file)
                      for el in system.iterfind("ssd:Elements/ssd:Component", NS)]
        for comp in components:
            units.add_fmu(comp.md)
        by_name = {c.name: c for c in components}
        if not components:
            raise ScenarioError(f"{file}: the system has no FMU component")
        if len(by_name) < len(components):
            raise ScenarioError(f"{file}: two components have the same name")
        bind_parameters(archive, ssd, system, by_name, units, file, etree)
    ours = root.find("ssd:Annotations/ssc:Annotation[@type='org.delta-cosim']/dc:Scenario", NS)
    specs = [fmu_spec(c, file) for c in components]
    connections, transforms = read_connections(system, by_name, units, ours, file)
    start, stop, step = read_times(root, components, ours, stop_time, file)
    check_times(start, stop, step, source)
    scheme, notes = _scheme(root, ours, file)
    tolerance, iterations, initial, metrics, non_finite = None, None, (), {}, "stop"
    if ours is not None:
        non_finite = ours.get("nonFinite", "stop")
        if non_finite not in NON_FINITE:
            raise ScenarioError(f"{located(file, ours)} nonFinite = {non_finite!r} must be one of {list(NON_FINITE)}")
        tolerance = float(ours.get("loopTolerance")) if ours.get("loopTolerance") else None
        iterations = int(ours.get("loopIterations")) if ours.get("loopIterations") else None
        initial = tuple((i.get("from"), i.get("to")) for i in ours.iterfind("dc:Initial", NS))
        for m in ours.iterfind("dc:Metric", NS):
            metrics[m.get("name")] = m.get("signal") if m.get("signal") is not None else \
                [s.get("name") for s in m.iterfind("dc:Signal", NS)]
        for a, b in initial:
            for end in (a, b):
                if end.split(".", 1)[0] not in by_name:
                    raise ScenarioError(f"{located(file, ours)}: the initial link {a} -> {b} names no component "
                                        f"{end.split('.', 1)[0]!r}")
    specs = [without_derived(s, initial) for s in specs]
    return Scenario(tuple(specs), tuple(connections), initial, start, stop, step, metrics, source, tolerance,
                    iterations, (), scheme, transforms, notes=notes, non_finite=non_finite)


def _scheme(root, ours, file: str) -> tuple:
    """(scheme, notes): our annotation's ``scheme`` where it gives one; else Jacobi where the DefaultExperiment
    carries OSP's ``FixedStepAlgorithm`` (libcosim runs such an archive so), with a note saying so; else
    Gauss-Seidel."""
    if ours is not None and ours.get("scheme") is not None:
        scheme = ours.get("scheme")
        if scheme not in SCHEMES:
            raise ScenarioError(f"{located(file, ours)} scheme = {scheme!r} must be one of {list(SCHEMES)}")
        return scheme, ()
    osp = root.find(f"ssd:DefaultExperiment/{OSP_FIXED_STEP}", NS)
    if osp is None:
        return "gauss_seidel", ()
    return "jacobi", (f"{file}: OSP's FixedStepAlgorithm: run as libcosim runs it, under the Jacobi scheme (every "
                      f"FMU steps on the outputs of the last communication point)",)


def _fmpy_ssd(path: Path):
    """fmpy's reading of the SSD: the schema check, and the parameter sets of the bindings."""
    from fmpy.ssp.ssd import read_ssd

    try:
        return read_ssd(str(path))
    except Exception as exc:   # fmpy raises Exception("Failed to validate ...") and lxml's errors
        lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
        raise ScenarioError(f"{path}: {SSD_MEMBER} is not valid SSP 1.0: "
                            f"{'; '.join(lines[:3]) or type(exc).__name__}") from None
