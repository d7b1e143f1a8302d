"""Units in an SSP archive (:class:`Units`): those the SSD, the parameter sets and the FMUs define, and
SI's, and the conversion between two of them (SI = factor * value + offset)."""
from __future__ import annotations

from ..common.errors import ScenarioError
from .contracts import SI_ALIASES, SI_UNITS
from .ssp_elements import NS

class Units:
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
