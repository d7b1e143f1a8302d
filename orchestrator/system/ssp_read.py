"""SSP 1.0 in: ``delta-cosim run SYSTEM.ssp`` builds a scenario from an archive (:func:`read_ssp`).

What the archive says becomes the scenario:

* **components**: each ``ssd:Component`` of type ``application/x-fmu-sharedlibrary`` is an FMU
  instance named as the component, its FMU file extracted from the archive into a cache folder
  of our own (:func:`cache_folder`; one copy per content); ``implementation`` picks the interface;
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
  time replaces its ``stopTime``).

An archive that ``delta-cosim export-ssp`` wrote carries annotations of our own
(``type="org.delta-cosim"``, :mod:`orchestrator.tools.ssp_export`): which of our FMUs each component
is, its contract, port maps, ``step_size_parameter`` and parameters as the scenario gave
them, the scheme, loop settings, ``[[initial]]`` links and ``[metrics]``. They come back,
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

import hashlib
import math
import os
import posixpath
import tempfile
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path

from .contracts import CONTRACTS, SI_ALIASES, SI_UNITS
from ..common.errors import ScenarioError
from .ports import parse_port, ports_for, unit_of
from .scenario import BUILTIN_FMUS, SCHEMES, FmuSpec, Scenario, check_times
from .ssp_format import DC, OSP, OURS

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "dc": DC,
}
_PREFIX = {uri: prefix for prefix, uri in NS.items()}
SSD_MEMBER = "SystemStructure.ssd"
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSV_TYPE = "application/x-ssp-parameter-set"
SSM_TYPE = "application/x-ssp-parameter-mapping"
_INTERFACES = {"any": "", "CoSimulation": "co_simulation", "ModelExchange": "model_exchange"}
_CAUSAL_FROM = ("output", "calculatedParameter")


# --- the elements it knows ---------------------------------------------------------------------------------------

_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")
_MAPPINGS = ("ssc:BooleanMappingTransformation", "ssc:IntegerMappingTransformation",
             "ssc:EnumerationMappingTransformation")
_CHILDREN = {
    "ssd:SystemStructureDescription": {"ssd:System", "ssd:Enumerations", "ssd:Units", "ssd:DefaultExperiment",
                                       "ssd:Annotations"},
    "ssd:System": {"ssd:Connectors", "ssd:ElementGeometry", "ssd:ParameterBindings", "ssd:Elements",
                   "ssd:Connections", "ssd:SignalDictionaries", "ssd:SystemGeometry", "ssd:GraphicalElements",
                   "ssd:Annotations"},
    "ssd:Elements": {"ssd:Component", "ssd:SignalDictionaryReference", "ssd:System"},
    "ssd:Component": {"ssd:Connectors", "ssd:ElementGeometry", "ssd:ParameterBindings", "ssd:Annotations"},
    "ssd:Connectors": {"ssd:Connector"},
    "ssd:Connector": {f"ssc:{t}" for t in _TYPES} | {"ssd:ConnectorGeometry", "ssd:Annotations"},
    "ssd:ParameterBindings": {"ssd:ParameterBinding"},
    "ssd:ParameterBinding": {"ssd:ParameterValues", "ssd:ParameterMapping", "ssd:Annotations"},
    "ssd:ParameterValues": {"ssv:ParameterSet"},
    "ssd:ParameterMapping": {"ssm:ParameterMapping"},
    "ssv:ParameterSet": {"ssv:Enumerations", "ssv:Units", "ssv:Parameters", "ssv:Annotations"},
    "ssv:Parameters": {"ssv:Parameter"},
    "ssv:Parameter": {f"ssv:{t}" for t in _TYPES} | {"ssv:Annotations"},
    "ssm:ParameterMapping": {"ssm:MappingEntry", "ssm:Annotations"},
    "ssm:MappingEntry": {"ssc:LinearTransformation", *_MAPPINGS, "ssm:Annotations"},
    "ssc:BooleanMappingTransformation": {"ssc:MapEntry"},
    "ssc:IntegerMappingTransformation": {"ssc:MapEntry"},
    "ssc:EnumerationMappingTransformation": {"ssc:MapEntry"},
    "ssd:Units": {"ssc:Unit"}, "ssv:Units": {"ssc:Unit"}, "ssc:Unit": {"ssc:BaseUnit"},
    "ssd:Enumerations": {"ssc:Enumeration"}, "ssv:Enumerations": {"ssc:Enumeration"},
    "ssc:Enumeration": {"ssc:Item", "ssc:Annotations"},
    "ssd:Connections": {"ssd:Connection"},
    "ssd:Connection": {"ssc:LinearTransformation", *_MAPPINGS, "ssd:ConnectionGeometry", "ssd:Annotations"},
    "ssd:DefaultExperiment": {"ssd:Annotations"},
    **{f"{p}:Annotations": {"ssc:Annotation"} for p in ("ssd", "ssv", "ssm", "ssc")},
    # OSP's annotations (com.opensimulationplatform) and ours (org.delta-cosim)
    "osp:Algorithm": {"osp:FixedStepAlgorithm"},
    "dc:Scenario": {"dc:Initial", "dc:Metric", "dc:Transform"},
    "dc:Metric": {"dc:Signal"},
    "dc:Component": {"dc:Port", "dc:Parameter"},
    "dc:Port": {"dc:Element"},
}
_LEAVES = {f"{p}:{t}" for p in ("ssc", "ssv") for t in _TYPES} | {
    "ssc:BaseUnit", "ssc:Item", "ssc:MapEntry", "ssc:LinearTransformation", "osp:StepSizeHint",
    "osp:FixedStepAlgorithm", "dc:Initial", "dc:Signal", "dc:Transform", "dc:Element", "dc:Parameter"}
_GRAPHICS = {"ssd:ElementGeometry", "ssd:ConnectorGeometry", "ssd:ConnectionGeometry", "ssd:SystemGeometry",
             "ssd:GraphicalElements"}
_ANNOTATION_ROOTS = {OSP: {"osp:StepSizeHint", "osp:Algorithm"}, OURS: {"dc:Scenario", "dc:Component"}}
_REFUSED = {
    ("ssd:Elements", "ssd:System"): "a nested system: the master runs one flat system of FMUs",
    ("ssd:System", "ssd:SignalDictionaries"): "a signal dictionary, which the master does not run",
    ("ssd:Elements", "ssd:SignalDictionaryReference"): "a signal dictionary reference, which the master does "
                                                       "not run",
    **{("ssd:Connection", m): "a mapping transformation on a connection, which the master cannot apply (it "
                              "applies linear transformations)" for m in _MAPPINGS},
    ("ssm:MappingEntry", "ssc:EnumerationMappingTransformation"):
        "a parameter mapping with an enumeration mapping, which the master cannot apply",
}


def _qname(el) -> str:
    uri, _, tag = el.tag[1:].partition("}") if el.tag.startswith("{") else ("", "", el.tag)
    return f"{_PREFIX[uri]}:{tag}" if uri in _PREFIX else (f"{{{uri}}}{tag}" if uri else tag)


def _where(file: str, el) -> str:
    return f"{file} line {el.sourceline}: <{_qname(el)}>"


def _check_elements(root, file: str, parent: str = None) -> None:
    """Refuse, naming it, the first element that the reader does not know or cannot run (``parent``: the
    element a document's root stands under, for a bound .ssv or .ssm file)."""
    def walk(el, parent):
        name = _qname(el)
        why = _REFUSED.get((parent, name))
        if why is not None:
            raise ScenarioError(f"{_where(file, el)} is {why}")
        if name in _GRAPHICS:
            return
        if name == "ssc:Annotation":
            allowed = _ANNOTATION_ROOTS.get(el.get("type"))
            if allowed is None:          # another tool's annotation: SSP says to ignore it
                return
            for child in el:
                if _qname(child) not in allowed:
                    raise ScenarioError(f"{_where(file, child)}: delta-cosim does not know this element of a "
                                        f"{el.get('type')!r} annotation")
                walk(child, name)
            return
        if parent is not None and name not in _CHILDREN.get(parent, ()) and not (
                parent == "ssc:Annotation" and name.split(":")[0] in ("osp", "dc")):
            raise ScenarioError(f"{_where(file, el)} (in <{parent}>): an element delta-cosim does not know")
        if name in _LEAVES:
            return
        if name not in _CHILDREN:
            raise ScenarioError(f"{_where(file, el)}: an element delta-cosim does not know")
        for child in el:
            if isinstance(child.tag, str):       # not a comment or a processing instruction
                walk(child, name)
    walk(root, parent)


# --- the FMU files --------------------------------------------------------------------------------------------

def cache_folder() -> Path:
    """Where FMUs from archives are extracted: ``$DELTA_COSIM_CACHE``, else ``$XDG_CACHE_HOME/delta-cosim``
    (``~/.cache/delta-cosim``), then ``ssp/``; a temporary folder of our own when that cannot be written."""
    base = os.environ.get("DELTA_COSIM_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "delta-cosim")
    folder = Path(base) / "ssp"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if os.access(folder, os.W_OK):
            return folder
    except OSError:
        pass
    folder = Path(tempfile.gettempdir()) / f"delta-cosim-{os.getuid()}" / "ssp"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _extract(archive: zipfile.ZipFile, member: str) -> Path:
    """The archive's ``member`` as a file in the cache, one folder per content (written once, atomically)."""
    data = archive.read(member)
    folder = cache_folder() / hashlib.sha256(data).hexdigest()[:24]
    target = folder / posixpath.basename(member)
    if not (target.is_file() and target.stat().st_size == len(data)):
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / f".{target.name}.{os.getpid()}.tmp"
        tmp.write_bytes(data)
        os.replace(tmp, target)
    return target


def _member(archive: zipfile.ZipFile, source: str, file: str, el) -> str:
    """The archive member a relative URI names (resolved against the SSD at the archive's root)."""
    if not source or ":" in source.split("/", 1)[0] or source.startswith("/"):
        raise ScenarioError(f"{_where(file, el)} source = {source!r}: only files inside the archive (a relative "
                            f"path) are read")
    name = posixpath.normpath(source)
    if name.startswith("..") or name not in archive.namelist():
        raise ScenarioError(f"{_where(file, el)} source = {source!r}: the archive holds no such file")
    return name


@dataclass
class _Described:
    """What :func:`orchestrator.system.ports.ports_for` needs of an FMU: its model description, by file."""

    path: Path
    name: str
    md: object

    def __post_init__(self):
        self.variables = {v.name: v for v in self.md.modelVariables}


# --- units ----------------------------------------------------------------------------------------------------

class _Units:
    """Unit definitions by name: (base-unit exponents without rad, factor, offset), SI = factor * v + offset."""

    def __init__(self):
        self.defined = {}

    def add(self, name, exponents: dict, factor: float, offset: float) -> None:
        if name and name not in self.defined:
            dims = {k: int(v) for k, v in exponents.items() if k != "rad" and int(v)}
            self.defined[name] = (dims, float(factor), float(offset))

    def add_xml(self, units_el) -> None:
        for unit in units_el.iterfind("ssc:Unit", NS):
            base = unit.find("ssc:BaseUnit", NS)
            attrs = dict(base.attrib) if base is not None else {}
            self.add(unit.get("name"), {k: v for k, v in attrs.items() if k not in ("factor", "offset")},
                     attrs.get("factor", 1.0), attrs.get("offset", 0.0))

    def add_fmu(self, md) -> None:
        for unit in getattr(md, "unitDefinitions", None) or []:
            base = unit.baseUnit
            if base is not None:
                self.add(unit.name, {k: getattr(base, k, 0) or 0 for k in ("kg", "m", "s", "A", "K", "mol", "cd")},
                         base.factor, base.offset)

    def lookup(self, name):
        if name in self.defined:
            return self.defined[name]
        si = SI_ALIASES.get(name, name if name in SI_UNITS else None)
        if si is not None:
            return {k: v for k, v in SI_UNITS[si].items() if k != "rad"}, 1.0, 0.0
        return None

    def conversion(self, source: str, target: str, what: str):
        """(factor, offset): the value in ``target`` units = factor * value in ``source`` units + offset."""
        if not source or not target or source == target:
            return 1.0, 0.0
        a, b = self.lookup(source), self.lookup(target)
        for unit, found in ((source, a), (target, b)):
            if found is None:
                raise ScenarioError(f"{what}: the unit {unit!r} is defined neither in the SSD's ssd:Units nor in "
                                    f"the FMU's UnitDefinitions, so {source!r} cannot be converted to {target!r}")
        if a[0] != b[0]:
            raise ScenarioError(f"{what}: the units {source!r} ({a[0] or 'dimensionless'}) and {target!r} "
                                f"({b[0] or 'dimensionless'}) have different dimensions")
        return a[1] / b[1], (a[2] - b[2]) / b[1]


# --- values ---------------------------------------------------------------------------------------------------

def _typed(kind: str, text, where: str):
    """An SSV value as the master sets it: Real float, Integer/Enumeration int, Boolean bool, String and Binary
    (hex) str."""
    try:
        if kind == "Real":
            return float(text)
        if kind in ("Integer", "Enumeration"):
            return int(text)
        if kind == "Boolean":
            return {"true": True, "1": True, "false": False, "0": False}[str(text).strip()]
        return "" if text is None else str(text)
    except (KeyError, TypeError, ValueError):
        raise ScenarioError(f"{where}: {text!r} is not a {kind} value") from None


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


# --- the reader -----------------------------------------------------------------------------------------------

@dataclass
class _Component:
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
        if _qname(root) != "ssd:SystemStructureDescription":
            raise ScenarioError(f"{file}: the root element is <{_qname(root)}>, not SSP 1.0's "
                                f"<ssd:SystemStructureDescription> ({NS['ssd']})")
        _check_elements(root, file)
        bound = [doc for binding in root.iterfind(".//ssd:ParameterBinding", NS)
                 for doc in _check_binding(archive, binding, path, file, etree)]
        ssd = _fmpy_ssd(path)
        units = _Units()
        for unit in ssd.units:
            units.add(unit.name, {k: getattr(unit, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd")},
                      unit.factor, unit.offset)
        for doc in [root] + bound:          # parameter sets' own units (fmpy does not read them)
            for units_el in doc.iterfind(".//ssv:Units", NS):
                units.add_xml(units_el)
        system = root.find("ssd:System", NS)
        components = [_component(archive, el, file) for el in system.iterfind("ssd:Elements/ssd:Component", NS)]
        for comp in components:
            units.add_fmu(comp.md)
        by_name = {c.name: c for c in components}
        if not components:
            raise ScenarioError(f"{file}: the system has no FMU component")
        if len(by_name) < len(components):
            raise ScenarioError(f"{file}: two components have the same name")
        _parameters(archive, ssd, system, by_name, units, file, etree)
    ours = root.find("ssd:Annotations/ssc:Annotation[@type='org.delta-cosim']/dc:Scenario", NS)
    specs = [_spec(c, file) for c in components]
    connections, transforms = _connections(system, by_name, units, ours, file)
    start, stop, step = _times(root, components, ours, stop_time, file)
    check_times(start, stop, step, source)
    scheme, tolerance, iterations, initial, metrics = "gauss_seidel", None, None, (), {}
    if ours is not None:
        scheme = ours.get("scheme", "gauss_seidel")
        if scheme not in SCHEMES:
            raise ScenarioError(f"{_where(file, ours)} scheme = {scheme!r} must be one of {list(SCHEMES)}")
        tolerance = float(ours.get("loopTolerance")) if ours.get("loopTolerance") else None
        iterations = int(ours.get("loopIterations")) if ours.get("loopIterations") else None
        initial = tuple((i.get("from"), i.get("to")) for i in ours.iterfind("dc:Initial", NS))
        for m in ours.iterfind("dc:Metric", NS):
            metrics[m.get("name")] = m.get("signal") if m.get("signal") is not None else \
                [s.get("name") for s in m.iterfind("dc:Signal", NS)]
        for a, b in initial:
            for end in (a, b):
                if end.split(".", 1)[0] not in by_name:
                    raise ScenarioError(f"{_where(file, ours)}: the initial link {a} -> {b} names no component "
                                        f"{end.split('.', 1)[0]!r}")
    specs = [_without_derived(s, initial) for s in specs]
    return Scenario(tuple(specs), tuple(connections), initial, start, stop, step, metrics, source, tolerance,
                    iterations, (), scheme, transforms)


def _fmpy_ssd(path: Path):
    """fmpy's reading of the SSD: the schema check, and the parameter sets of the bindings."""
    from fmpy.ssp.ssd import read_ssd

    try:
        return read_ssd(str(path))
    except Exception as exc:   # fmpy raises Exception("Failed to validate ...") and lxml's errors
        lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
        raise ScenarioError(f"{path}: {SSD_MEMBER} is not valid SSP 1.0: "
                            f"{'; '.join(lines[:3]) or type(exc).__name__}") from None


def _check_binding(archive, binding, path: Path, file: str, etree) -> list:
    """A parameter binding the reader can apply: an SSV set (a file in the archive, or inline) resolved against
    the SSD, its mapping an SSM (a file, or inline). Returns the bound files' documents, checked as the SSD is."""
    kind = binding.get("type", SSV_TYPE)
    if kind != SSV_TYPE:
        raise ScenarioError(f"{_where(file, binding)} type = {kind!r}: only {SSV_TYPE} bindings are read")
    if binding.get("sourceBase", "SSD") != "SSD":
        raise ScenarioError(f"{_where(file, binding)} sourceBase = {binding.get('sourceBase')!r}: only sources "
                            f"relative to the SSD are read")
    files = []
    if binding.get("source") is not None:
        files.append((_member(archive, binding.get("source"), file, binding), "ssv:ParameterSet",
                      "ssd:ParameterValues"))
    for mapping in binding.iterfind("ssd:ParameterMapping", NS):
        if mapping.get("type", SSM_TYPE) != SSM_TYPE:
            raise ScenarioError(f"{_where(file, mapping)} type = {mapping.get('type')!r}: only {SSM_TYPE} "
                                f"mappings are read")
        if mapping.get("source") is not None:
            files.append((_member(archive, mapping.get("source"), file, mapping), "ssm:ParameterMapping",
                          "ssd:ParameterMapping"))
    docs = []
    for member, tag, parent in files:
        where = f"{path}: {member}"
        try:
            doc = etree.fromstring(archive.read(member))
        except etree.XMLSyntaxError as exc:
            raise ScenarioError(f"{where}: not valid XML: {exc}") from None
        if _qname(doc) != tag:
            raise ScenarioError(f"{where}: the root element is <{_qname(doc)}>, not <{tag}>")
        _check_elements(doc, where, parent)
        docs.append(doc)
    return docs


def _component(archive, el, file: str) -> _Component:
    """One FMU component: its file extracted, its model description, connectors, step and our annotation."""
    from ..common.errors import FmuFileError
    from ..fmi.files import read_fmu_file

    name = el.get("name")
    kind = el.get("type", FMU_TYPE)
    if kind != FMU_TYPE:
        what = "a nested system (an SSD or SSP as a component)" if "ssp" in kind else "not an FMU"
        raise ScenarioError(f"{_where(file, el)} {name!r} has type = {kind!r}: {what}; the master runs FMUs "
                            f"({FMU_TYPE})")
    implementation = el.get("implementation", "any")
    if implementation not in _INTERFACES:
        raise ScenarioError(f"{_where(file, el)} {name!r}: implementation = {implementation!r} is not run (only "
                            f"{', '.join(_INTERFACES)})")
    member = _member(archive, el.get("source"), file, el)
    if not member.lower().endswith(".fmu"):
        raise ScenarioError(f"{_where(file, el)} {name!r}: source = {member!r} is not an FMU (.fmu)")
    path = _extract(archive, member)
    interface = _INTERFACES[implementation]
    ours = el.find("ssd:Annotations/ssc:Annotation[@type='org.delta-cosim']/dc:Component", NS)
    if ours is not None and ours.get("interface"):
        interface = ours.get("interface")
    try:
        md, _ = read_fmu_file(path, interface)
    except FmuFileError as exc:
        raise ScenarioError(f"{_where(file, el)} {name!r} ({member}): {exc.reason}") from None
    connectors = {}
    for c in el.iterfind("ssd:Connectors/ssd:Connector", NS):
        typed = next((t for t in c if isinstance(t.tag, str) and _qname(t).startswith("ssc:")), None)
        connectors[c.get("name")] = (c.get("kind"), None if typed is None else _qname(typed)[4:],
                                     None if typed is None else typed.get("unit"))
    hint = el.find("ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']/osp:StepSizeHint", NS)
    step = None
    if hint is not None:
        step = _number(hint.get("value"), f"{_where(file, hint)} value", positive=True)
    return _Component(name, el, path, md, interface, connectors, step, ours)


def _number(text, where: str, positive: bool = False) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ScenarioError(f"{where} = {text!r} must be a number") from None
    if not math.isfinite(value) or (positive and value <= 0):
        raise ScenarioError(f"{where} = {text!r} must be a finite number{' > 0' if positive else ''}")
    return value


def _variable(comp: _Component, name: str, where: str):
    for var in comp.md.modelVariables:
        if var.name == name:
            return var
    raise ScenarioError(f"{where}: FMU component {comp.name!r} ({comp.path.name}) has no variable {name!r}")


def _unit(comp: _Component, name: str) -> str:
    """The unit of a connector: the SSD's, else the FMU variable's declared one ("" when none)."""
    declared = comp.connectors.get(name)
    if declared is not None and declared[2]:
        return declared[2]
    var = next((v for v in comp.md.modelVariables if v.name == name), None)
    return unit_of(var) if var is not None else ""


# --- parameters -----------------------------------------------------------------------------------------------

def _parameters(archive, ssd, system, by_name: dict, units: _Units, file: str, etree) -> None:
    """Every component's parameter values from the bindings (component bindings first, then the system's, each
    in document order), through their mappings, in the FMU variable's unit: ``_Component.parameters``."""
    for comp in by_name.values():
        comp.parameters = {}
    fmpy_components = {c.name: c for c in ssd.system.elements if hasattr(c, "source")}
    raw = {c.name: c.el for c in by_name.values()}
    bindings = []
    for name, comp in by_name.items():
        raw_bindings = list(raw[name].iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS))
        bindings += [(comp, b, r) for b, r in zip(fmpy_components[name].parameterBindings, raw_bindings)]
    raw_system = list(system.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS))
    bindings += [(None, b, r) for b, r in zip(ssd.system.parameterBindings, raw_system)]
    for comp, binding, el in bindings:
        mapping = _mapping(archive, el, file, etree)
        prefix = el.get("prefix") or ""
        where = f"{_where(file, el)}" + (f" ({el.get('source')})" if el.get("source") else "")
        for parameter_set in binding.parameterValues:
            for p in parameter_set.parameters:
                name = prefix + p.name
                entry = mapping.get(name)
                target_name = name if entry is None else entry["target"]
                if comp is None:
                    head, _, rest = target_name.partition(".")
                    target = by_name.get(head)
                    if target is None or not rest:
                        raise ScenarioError(f"{where}: parameter {name!r} names no component of the system "
                                            f"(system-level names are component.variable)")
                    variable = rest
                else:
                    target, variable = comp, target_name
                what = f"{where}: parameter {name!r}"
                var = _variable(target, variable, what)
                value = _typed(p.type, p.value, what)
                if entry is not None:
                    value = _apply_mapping(entry, value, p.type, what)
                if p.type == "Real" and var.type in ("Real", "Float64", "Float32") and \
                        not (entry is not None and entry["suppress"]):
                    factor, offset = units.conversion(p.unit or "", _unit(target, variable) if p.unit else "", what)
                    if (factor, offset) != (1.0, 0.0):
                        value = factor * value + offset
                target.parameters[variable] = value


def _mapping(archive, binding, file: str, etree) -> dict:
    """{source name: {"target", "transform" (element or None), "suppress"}} of a binding's ssm:ParameterMapping."""
    out = {}
    for m in binding.iterfind("ssd:ParameterMapping", NS):
        if m.get("source") is not None:
            root = etree.fromstring(archive.read(_member(archive, m.get("source"), file, m)))
        else:
            root = m.find("ssm:ParameterMapping", NS)
            if root is None:
                continue
        for entry in root.iterfind("ssm:MappingEntry", NS):
            transform = next((t for t in entry if isinstance(t.tag, str) and _qname(t).startswith("ssc:")), None)
            out[entry.get("source")] = {"target": entry.get("target"), "transform": transform,
                                        "suppress": entry.get("suppressUnitConversion") == "true",
                                        "where": _where(file if m.get("source") is None else m.get("source"), entry)}
    return out


def _apply_mapping(entry: dict, value, kind: str, what: str):
    t = entry["transform"]
    if t is None:
        return value
    name = _qname(t)
    if name == "ssc:LinearTransformation":
        if kind != "Real":
            raise ScenarioError(f"{entry['where']}: a LinearTransformation of the {kind} parameter in {what}: "
                                f"the master applies it to Reals only")
        return float(t.get("factor", 1.0)) * value + float(t.get("offset", 0.0))
    if name in ("ssc:BooleanMappingTransformation", "ssc:IntegerMappingTransformation"):
        cast = (lambda v: _typed("Boolean", v, what)) if "Boolean" in name else int
        for e in t.iterfind("ssc:MapEntry", NS):
            if cast(e.get("source")) == value:
                return cast(e.get("target"))
        return value
    raise ScenarioError(f"{entry['where']}: <{name}> in {what} is a transformation the master cannot apply")


def _spec(comp: _Component, file: str) -> FmuSpec:
    """The FmuSpec of a component: from its bindings, or, with our annotation, as the scenario gave it."""
    ours = comp.ours
    if ours is None:
        return FmuSpec(comp.name, str(comp.path), dict(comp.parameters), step_size=comp.step,
                       interface=comp.interface)
    where = _where(file, ours)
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


def _without_derived(spec: FmuSpec, initial) -> FmuSpec:
    """Leave out the values export-ssp derived for other tools: the step_size_parameter (the master sets it)
    and the targets of [[initial]] links (the links set them)."""
    from ..fmi.values import split_element

    targets = {b.split(".", 1)[1] for a, b in initial if b.split(".", 1)[0] == spec.name}
    kept = {k: v for k, v in spec.parameters.items()
            if k != spec.step_size_parameter and k not in targets and split_element(k)[0] not in targets}
    return replace(spec, parameters=kept)


# --- connections ----------------------------------------------------------------------------------------------

def _connections(system, by_name: dict, units: _Units, ours, file: str) -> tuple:
    """([(from, to)], {(from, to): (factor, offset)}): every ssd:Connection, output to input, in the master's
    terms (contract names through port maps), each with the transformation it carries (none: identity)."""
    from .ssp_format import connection
    from .ports import Port

    annotated = {}
    if ours is not None:
        for t in ours.iterfind("dc:Transform", NS):
            annotated[t.get("from"), t.get("to")] = (float(t.get("factor")), float(t.get("offset")))
    pairs, transforms, fed = [], {}, {}
    for el in system.iterfind("ssd:Connections/ssd:Connection", NS):
        where = _where(file, el)
        ends = []
        for side in ("start", "end"):
            element, connector = el.get(f"{side}Element"), el.get(f"{side}Connector")
            if element is None:
                raise ScenarioError(f"{where} connects the system's own connector {connector!r}: the master "
                                    f"connects components only")
            comp = by_name.get(element)
            if comp is None:
                raise ScenarioError(f"{where}: {side}Element = {element!r} is no FMU component of the system")
            var = _variable(comp, connector, where)
            kind = comp.connectors.get(connector, (None,))[0] or var.causality
            ends.append((comp, connector, kind))
        if ends[0][2] not in _CAUSAL_FROM and ends[1][2] in _CAUSAL_FROM:
            ends.reverse()
        (a, x, ka), (b, y, kb) = ends
        if ka != "output" or kb != "input":
            raise ScenarioError(f"{where} joins {a.name}.{x} ({ka}) and {b.name}.{y} ({kb}): the master connects an "
                                f"output to an input")
        factor, offset = 1.0, 0.0
        real = a.connectors.get(x, (None, None))[1] in (None, "Real") and _variable(a, x, where).type == "Real"
        if real and el.get("suppressUnitConversion", "false") not in ("true", "1"):
            factor, offset = units.conversion(_unit(a, x), _unit(b, y), f"{where} {a.name}.{x} -> {b.name}.{y}")
        t = el.find("ssc:LinearTransformation", NS)
        if t is not None:
            f = _number(t.get("factor", 1.0), f"{_where(file, t)} factor")
            o = _number(t.get("offset", 0.0), f"{_where(file, t)} offset")
            factor, offset = f * factor, f * offset + o
        pa = (a.ports or {}).get(x) or Port(x, x)
        pb = (b.ports or {}).get(y) or Port(y, y)
        source, target = f"{a.name}.{pa.contract}", f"{b.name}.{pb.contract}"
        if target in fed:
            raise ScenarioError(f"{where}: {b.name}.{y} is fed twice (also from {fed[target]})")
        fed[target] = f"{a.name}.{x}"
        ports = {a.name: {pa.contract: pa}}
        ports.setdefault(b.name, {})[pb.contract] = pb

        def written(transform=None):     # what export-ssp writes for this link (orchestrator.system.ssp_format.connection)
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


# --- times ----------------------------------------------------------------------------------------------------

def _times(root, components, ours, stop_time, file: str) -> tuple:
    """(start, stop, base step) in s (module docstring)."""
    experiment = root.find("ssd:DefaultExperiment", NS)
    start = 0.0 if experiment is None or experiment.get("startTime") is None else \
        _number(experiment.get("startTime"), f"{_where(file, experiment)} startTime")
    if stop_time is not None:
        stop = float(stop_time)
    elif experiment is not None and experiment.get("stopTime") is not None:
        stop = _number(experiment.get("stopTime"), f"{_where(file, experiment)} stopTime")
    else:
        raise ScenarioError(f"{file}: no ssd:DefaultExperiment stopTime: give stop_time", argument="stop_time")
    step = None
    if ours is not None and ours.get("stepSize") is not None:
        step = _number(ours.get("stepSize"), f"{_where(file, ours)} stepSize", positive=True)
    algorithm = None if experiment is None else experiment.find(
        "ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']/osp:Algorithm/osp:FixedStepAlgorithm", NS)
    if step is None and algorithm is not None:
        step = _number(algorithm.get("baseStepSize"), f"{_where(file, algorithm)} baseStepSize", positive=True)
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
