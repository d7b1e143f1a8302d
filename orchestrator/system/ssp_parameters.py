"""Parameter values in an SSP archive: the bindings the reader can apply (:func:`check_binding`: SSV sets
and their SSM mappings, bound files or inline) and every component's values from them, through the mappings
and in the FMU variable's unit (:func:`bind_parameters`)."""
from __future__ import annotations

from pathlib import Path

from ..common.errors import ScenarioError
from .ssp_archive import archive_member
from .ssp_elements import NS, check_elements, located, qname
from .ssp_structure import connector_unit, fmu_variable
from .ssp_units import Units

SSV_TYPE = "application/x-ssp-parameter-set"
SSM_TYPE = "application/x-ssp-parameter-mapping"


def check_binding(archive, binding, path: Path, file: str, etree) -> list:
    """A parameter binding the reader can apply: an SSV set (a file in the archive, or inline) resolved against
    the SSD, its mapping an SSM (a file, or inline). Returns the bound files' documents, checked as the SSD is."""
    kind = binding.get("type", SSV_TYPE)
    if kind != SSV_TYPE:
        raise ScenarioError(f"{located(file, binding)} type = {kind!r}: only {SSV_TYPE} bindings are read")
    if binding.get("sourceBase", "SSD") != "SSD":
        raise ScenarioError(f"{located(file, binding)} sourceBase = {binding.get('sourceBase')!r}: only sources "
                            f"relative to the SSD are read")
    files = []
    if binding.get("source") is not None:
        files.append((archive_member(archive, binding.get("source"), file, binding), "ssv:ParameterSet",
                      "ssd:ParameterValues"))
    for mapping in binding.iterfind("ssd:ParameterMapping", NS):
        if mapping.get("type", SSM_TYPE) != SSM_TYPE:
            raise ScenarioError(f"{located(file, mapping)} type = {mapping.get('type')!r}: only {SSM_TYPE} "
                                f"mappings are read")
        if mapping.get("source") is not None:
            files.append((archive_member(archive, mapping.get("source"), file, mapping), "ssm:ParameterMapping",
                          "ssd:ParameterMapping"))
    docs = []
    for member, tag, parent in files:
        where = f"{path}: {member}"
        try:
            doc = etree.fromstring(archive.read(member))
        except etree.XMLSyntaxError as exc:
            raise ScenarioError(f"{where}: not valid XML: {exc}") from None
        if qname(doc) != tag:
            raise ScenarioError(f"{where}: the root element is <{qname(doc)}>, not <{tag}>")
        check_elements(doc, where, parent)
        docs.append(doc)
    return docs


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


def bind_parameters(archive, ssd, system, by_name: dict, units: Units, file: str, etree) -> None:
    """Every component's parameter values from the bindings (component bindings first, then the system's, each
    in document order), through their mappings, in the FMU variable's unit: ``Component.parameters``."""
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
        where = f"{located(file, el)}" + (f" ({el.get('source')})" if el.get("source") else "")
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
                var = fmu_variable(target, variable, what)
                value = _typed(p.type, p.value, what)
                if entry is not None:
                    value = _apply_mapping(entry, value, p.type, what)
                if p.type == "Real" and var.type in ("Real", "Float64", "Float32") and \
                        not (entry is not None and entry["suppress"]):
                    unit = connector_unit(target, variable) if p.unit else ""
                    factor, offset = units.conversion(p.unit or "", unit, what)
                    if (factor, offset) != (1.0, 0.0):
                        value = factor * value + offset
                target.parameters[variable] = value


def _mapping(archive, binding, file: str, etree) -> dict:
    """{source name: {"target", "transform" (element or None), "suppress"}} of a binding's ssm:ParameterMapping."""
    out = {}
    for m in binding.iterfind("ssd:ParameterMapping", NS):
        if m.get("source") is not None:
            root = etree.fromstring(archive.read(archive_member(archive, m.get("source"), file, m)))
        else:
            root = m.find("ssm:ParameterMapping", NS)
            if root is None:
                continue
        for entry in root.iterfind("ssm:MappingEntry", NS):
            transform = next((t for t in entry if isinstance(t.tag, str) and qname(t).startswith("ssc:")), None)
            out[entry.get("source")] = {"target": entry.get("target"), "transform": transform,
                                        "suppress": entry.get("suppressUnitConversion") == "true",
                                        "where": located(file if m.get("source") is None else m.get("source"), entry)}
    return out


def _apply_mapping(entry: dict, value, kind: str, what: str):
    t = entry["transform"]
    if t is None:
        return value
    name = qname(t)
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
