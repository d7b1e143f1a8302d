"""The elements of an SSP 1.0 archive's documents that :func:`orchestrator.system.ssp_read.read_ssp` knows
(:func:`check_elements`): the namespaces (:data:`NS`), which element may stand under which, the ones it
refuses and why, and how an element is named in a message (:func:`located`: file, line and element)."""
from __future__ import annotations

from ..common.errors import ScenarioError
from .ssp_format import NAMESPACES, OSP, OURS

NS = {**NAMESPACES,
      "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
      "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary"}
_PREFIX = {uri: prefix for prefix, uri in NS.items()}
OSP_FIXED_STEP = ("ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']"
                  "/osp:Algorithm/osp:FixedStepAlgorithm")
"""Where a DefaultExperiment carries OSP's fixed-step algorithm (its baseStepSize), as a path under it (for NS)."""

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


def qname(el) -> str:
    uri, _, tag = el.tag[1:].partition("}") if el.tag.startswith("{") else ("", "", el.tag)
    return f"{_PREFIX[uri]}:{tag}" if uri in _PREFIX else (f"{{{uri}}}{tag}" if uri else tag)


def located(file: str, el) -> str:
    return f"{file} line {el.sourceline}: <{qname(el)}>"


def check_elements(root, file: str, parent: str = None) -> None:
    """Refuse, naming it, the first element that the reader does not know or cannot run (``parent``: the
    element a document's root stands under, for a bound .ssv or .ssm file)."""
    def walk(el, parent):
        name = qname(el)
        why = _REFUSED.get((parent, name))
        if why is not None:
            raise ScenarioError(f"{located(file, el)} is {why}")
        if name in _GRAPHICS:
            return
        if name == "ssc:Annotation":
            allowed = _ANNOTATION_ROOTS.get(el.get("type"))
            if allowed is None:          # another tool's annotation: SSP says to ignore it
                return
            for child in el:
                if qname(child) not in allowed:
                    raise ScenarioError(f"{located(file, child)}: delta-cosim does not know this element of a "
                                        f"{el.get('type')!r} annotation")
                walk(child, name)
            return
        if parent is not None and name not in _CHILDREN.get(parent, ()) and not (
                parent == "ssc:Annotation" and name.split(":")[0] in ("osp", "dc")):
            raise ScenarioError(f"{located(file, el)} (in <{parent}>): an element delta-cosim does not know")
        if name in _LEAVES:
            return
        if name not in _CHILDREN:
            raise ScenarioError(f"{located(file, el)}: an element delta-cosim does not know")
        for child in el:
            if isinstance(child.tag, str):       # not a comment or a processing instruction
                walk(child, name)
    walk(root, parent)
