"""Variable groups of OSP system structures: each FMU's ``<model>_OspModelDescription.xml``, read as libcosim's
``osp_config_parser`` reads it (libcosim 0.11, ``load_osp_model_description``), and the connections they make.

* **Where:** ``<modelName>_OspModelDescription.xml`` (``modelName`` from the FMU's modelDescription.xml) next to
  the FMU file, else next to the system structure. A simulator without one has no groups.
* **What:** each child element of ``<VariableGroups>`` is a group, its tag the group's type (``LinearMechanicalPort``,
  ``Force``, ...) and its ``name`` the key; inside it, a ``<Variable ref="...">`` is one of its variables, and any
  other element a nested group, read the same way. Variables and nested groups keep their document order.
* **Finding a group by name:** a top-level group first, else the nested groups, depth first in document order. A
  name that two nested groups share is refused (libcosim takes whichever its hash map gives first).
* **Connecting two groups** (``<VariableGroupConnection>``): their nested groups pairwise, in order, then their own
  variables pairwise, in order; each pair of counts must match, or the connection is refused naming both sizes.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..common.errors import ScenarioError
from .osp_xml import tag


@dataclass(frozen=True)
class VariableGroup:
    """One group of an OspModelDescription.xml: its ``name``, its type (the element's tag), the variables it holds
    directly and its nested groups, in document order."""

    name: str
    type: str
    variables: tuple = ()
    groups: tuple = field(default_factory=tuple)


def _group(el, file: Path) -> VariableGroup:
    variables, groups = [], []
    for child in el:
        if not isinstance(child.tag, str):
            continue
        if tag(child) == "Variable":
            if not child.get("ref"):
                raise ScenarioError(f"{file} line {child.sourceline}: <Variable> needs its ref (the FMU variable)")
            variables.append(child.get("ref"))
        else:
            groups.append(_group(child, file))
    if not el.get("name"):
        raise ScenarioError(f"{file} line {el.sourceline}: <{tag(el)}> needs a name")
    return VariableGroup(el.get("name"), tag(el), tuple(variables), tuple(groups))


def model_groups(fmu_path: Path, model_name: str, structure: Path) -> tuple:
    """(top-level groups by name, the file read or None) of the FMU at ``fmu_path`` (model ``model_name``)."""
    from lxml import etree

    name = f"{model_name}_OspModelDescription.xml"
    for folder in (Path(fmu_path).parent, Path(structure).parent):
        file = folder / name
        if file.is_file():
            try:
                root = etree.parse(str(file)).getroot()
            except etree.XMLSyntaxError as exc:
                raise ScenarioError(f"{file}: not valid XML: {exc}") from None
            top = next((c for c in root if isinstance(c.tag, str) and tag(c) == "VariableGroups"), None)
            groups = [] if top is None else [_group(c, file) for c in top if isinstance(c.tag, str)]
            return {g.name: g for g in groups}, file
    return {}, None


def find_group(groups: dict, name: str, where: str) -> VariableGroup:
    """The group ``name``: a top-level one, else a nested one (module docstring); ScenarioError naming it."""
    if name in groups:
        return groups[name]
    found = []

    def walk(group):
        for g in group.groups:
            if g.name == name:
                found.append(g)
            walk(g)
    for g in groups.values():
        walk(g)
    if not found:
        raise ScenarioError(f"{where}: no variable group {name!r} (groups: {', '.join(groups) or 'none'})")
    if len(found) > 1:
        raise ScenarioError(f"{where}: {len(found)} nested variable groups are named {name!r}; name a group that "
                            f"is unique, or its enclosing group")
    return found[0]


def paired_variables(a: VariableGroup, b: VariableGroup, where: str) -> list:
    """[(variable of a, variable of b)]: the two groups connected element by element (module docstring)."""
    if len(a.groups) != len(b.groups):
        raise ScenarioError(f"{where}: group {a.name!r} holds {len(a.groups)} groups and {b.name!r} holds "
                            f"{len(b.groups)}: connected groups must have the same size")
    pairs = []
    for x, y in zip(a.groups, b.groups):
        pairs += paired_variables(x, y, where)
    if len(a.variables) != len(b.variables):
        raise ScenarioError(f"{where}: group {a.name!r} holds {len(a.variables)} variables and {b.name!r} holds "
                            f"{len(b.variables)}: connected groups must have the same size")
    return pairs + list(zip(a.variables, b.variables))
