"""Port maps: a foreign FMU's own names and units, seen through its contract's names in SI.

A scenario maps each contract variable to the FMU's variables (``[fmus.<instance>.ports]``,
README "Scenarios"):

    contract value in SI = scale * FMU value + offset           (offset in SI)

* an explicit ``scale`` and/or ``offset`` replaces the unit's conversion (the other one
  defaults to 1 or 0); it is not combined with it;
* without them, the conversion comes from the FMU variable's declared unit (its
  ``unit``, or its ``declaredType``'s, in ``<UnitDefinitions>``: BaseUnit ``factor``
  and ``offset``); a variable with no unit is taken as SI; a unit that is neither SI,
  nor defined, nor given a scale is refused naming the variable and the unit, and so
  is a defined unit of another dimension than the contract's;
* inputs and parameters use the inverse map; a contract variable without a map keeps
  its own name.

:func:`resolve` applies a scenario's maps to a loaded FMU and returns either the FMU
itself (nothing to translate) or a :class:`MappedFmu`, which the master drives exactly
like an FMU, by contract names in SI.
"""
from __future__ import annotations

from dataclasses import dataclass

from .contracts import CONTRACTS, SI_ALIASES, SI_UNITS, ContractError, ContractVariable
from ..common.errors import ScenarioError
from ..fmi.values import expand_name, split_element


@dataclass(frozen=True)
class PortSpec:
    """One contract variable's map, as the scenario gives it."""

    names: tuple                 #: the FMU's variable names, one per contract element
    scale: float = None          #: SI per FMU unit; None: from the unit (or 1 with an offset)
    offset: tuple = None         #: SI, one per element; None: from the unit (or 0 with a scale)


def parse_port(value, variable: ContractVariable, where: str) -> PortSpec:
    """A scenario's map for ``variable``: a name, a list of names, or {names, scale, offset}."""
    table = value if isinstance(value, dict) else {"names": value}
    unknown = sorted(set(table) - {"names", "scale", "offset"})
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {unknown}; allowed: ['names', 'offset', 'scale']")
    names = table.get("names")
    names = [names] if isinstance(names, str) else names
    if not isinstance(names, list) or not all(isinstance(n, str) and n for n in names) or \
            len(names) != variable.size:
        raise ScenarioError(f"{where}: names = {table.get('names')!r} must be {variable.size} FMU variable "
                            f"name(s), one per element of {variable.name}")
    scale, offset = table.get("scale"), table.get("offset")
    if scale is not None and (isinstance(scale, bool) or not isinstance(scale, (int, float)) or scale == 0
                              or scale != scale or abs(scale) == float("inf")):
        raise ScenarioError(f"{where}: scale = {scale!r} must be a finite number other than 0")
    if offset is not None:
        offsets = offset if isinstance(offset, list) else [offset] * variable.size
        if len(offsets) != variable.size or not all(
                isinstance(o, (int, float)) and not isinstance(o, bool) and abs(o) < float("inf") for o in offsets):
            raise ScenarioError(f"{where}: offset = {offset!r} must be a finite number (SI) or a list of "
                                f"{variable.size}")
        offset = tuple(float(o) for o in offsets)
    return PortSpec(tuple(names), None if scale is None else float(scale), offset)


def parse_ports(table, contract: str, where: str) -> dict:
    """{contract variable name: PortSpec} of a ``[fmus.<instance>.ports]`` table."""
    if not isinstance(table, dict):
        raise ScenarioError(f"{where} must be a table")
    if not contract:
        raise ScenarioError(f"{where}: port maps need a contract (contract = \"plant\")")
    variables = CONTRACTS[contract]
    unknown = sorted(set(table) - set(variables))
    if unknown:
        raise ScenarioError(f"{where}: {unknown} are not variables of the {contract} contract; "
                            f"they are {list(variables)}")
    return {name: parse_port(value, variables[name], f"{where}.{name}") for name, value in table.items()}


@dataclass(frozen=True)
class Port:
    """One contract element and the FMU variable behind it: SI = scale * FMU value + offset."""

    contract: str
    name: str
    scale: float = 1.0
    offset: float = 0.0

    @property
    def identity(self) -> bool:
        return self.contract == self.name and self.scale == 1.0 and self.offset == 0.0


def unit_of(var) -> str:
    """The unit name a model variable declares (its own, else its declaredType's); "" when none."""
    unit = getattr(var, "unit", None)
    if not unit and getattr(var, "declaredType", None) is not None:
        unit = getattr(var.declaredType, "unit", None)
    return unit or ""


def unit_conversion(md, var, si: str):
    """(scale, offset) from ``var``'s declared unit to the SI unit ``si``; raises ValueError saying why not."""
    unit = unit_of(var)
    if not unit:
        return 1.0, 0.0
    defined = {u.name: u for u in (getattr(md, "unitDefinitions", None) or [])}
    base = getattr(defined.get(unit), "baseUnit", None)
    if base is not None:
        dims = {k: getattr(base, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd") if getattr(base, k)}
        want = {k: v for k, v in SI_UNITS[si].items() if k != "rad"}
        if dims != want:    # rad is left out: tools disagree on whether an angle has a dimension
            raise ValueError(f"its unit {unit!r} is {dims or 'dimensionless'}, not the {si} the contract needs")
        return float(base.factor), float(base.offset)
    if SI_ALIASES.get(unit) == si:
        return 1.0, 0.0
    raise ValueError(f"its unit {unit!r} is neither {si} nor defined in the FMU's UnitDefinitions, "
                     f"and the port map gives no scale")


def ports_for(fmu, contract: str, specs: dict, where: str) -> list:
    """Every contract element's :class:`Port` on this FMU; raises ContractError naming every problem."""
    problems, ports = [], []
    for variable in CONTRACTS[contract].values():
        spec = specs.get(variable.name)
        names = list(spec.names) if spec is not None else variable.elements
        for i, (element, name) in enumerate(zip(variable.elements, names)):
            var = fmu.variables.get(name)
            label = element if name == element else f"{element} (mapped to {name})"
            if var is None:
                problems.append(f"missing {variable.causality} {label}")
                continue
            if var.causality != variable.causality:
                problems.append(f"{label} has causality {var.causality}, expected {variable.causality}")
                continue
            if spec is not None and (spec.scale is not None or spec.offset is not None):
                scale = 1.0 if spec.scale is None else spec.scale
                offset = 0.0 if spec.offset is None else spec.offset[i]
            else:
                try:
                    scale, offset = unit_conversion(fmu.md, var, variable.unit)
                except ValueError as exc:
                    problems.append(f"{label}: {exc}")
                    continue
            ports.append(Port(element, name, scale, offset))
    if problems:
        raise ContractError(f"{where}: FMU '{fmu.name}' ({fmu.path.name}) does not meet the {contract} contract: "
                            + "; ".join(problems))
    return ports


def resolve(fmu, contract: str, specs: dict, where: str = "scenario"):
    """The FMU as the master should see it: itself, or a :class:`MappedFmu` when a name or unit differs."""
    ports = ports_for(fmu, contract, specs, where)
    return fmu if all(p.identity for p in ports) else MappedFmu(fmu, ports)


class MappedFmu:
    """An FMU seen through port maps: contract names, SI values; everything else passes through.

    Its variables are the contract elements (each backed by the FMU variable it maps to)
    and every FMU variable that no port uses, under its own name.
    """

    def __init__(self, fmu, ports):
        self._fmu = fmu
        self._ports = {p.contract: p for p in ports}
        used = {p.name for p in ports}
        self._hidden = used - set(self._ports)
        self.variables = {**{p.contract: fmu.variables[p.name] for p in ports},
                          **{n: v for n, v in fmu.variables.items() if n not in used and n not in self._ports}}

    def __getattr__(self, name):
        return getattr(self._fmu, name)

    def __setattr__(self, name, value):
        if name in ("_fmu", "_ports", "variables", "_hidden"):
            object.__setattr__(self, name, value)
        else:
            setattr(self._fmu, name, value)     # e.g. the master's ``fmu.time``

    def _port(self, name) -> Port:
        return self._ports.get(name) or Port(name, name)

    def output_names(self) -> list:
        return [n for name, v in self.variables.items() if v.causality == "output" for n in self.elements(name)]

    def input_names(self) -> list:
        return [n for name, v in self.variables.items() if v.causality == "input" for n in self.elements(name)]

    def variable(self, name: str):
        return self.element(name)[0]

    def element(self, name: str):
        """As :meth:`orchestrator.fmi.base.FmuBase.element`, by contract names (the FMU's names behind ports are hidden)."""
        var = self.variables.get(name)
        if var is not None:
            return var, None
        if split_element(name)[0] in self._hidden:
            raise KeyError(f"FMU '{self._fmu.name}' ({self._fmu.path.name}) has no variable '{name}'")
        return self._fmu.element(name)

    def elements(self, name: str) -> list:
        return expand_name(self.variables, self._fmu.shape, name, f"FMU '{self._fmu.name}' ({self._fmu.path.name})")

    def kind(self, name: str) -> str:
        return self.variable(name).type

    def dependencies(self) -> dict:
        """The FMU's output dependencies (:meth:`orchestrator.fmi.base.FmuBase.dependencies`) by contract names."""
        rename = {p.name: p.contract for p in self._ports.values()}
        return {rename.get(out, out): None if ins is None else {rename.get(i, i) for i in ins}
                for out, ins in self._fmu.dependencies().items()}

    def reader(self, names):
        """Values of ``names`` (contract names in SI; other variables as the FMU gives them)."""
        ports = [self._port(n) for n in names]
        raw = self._fmu.reader([p.name for p in ports])
        if all(p.scale == 1.0 and p.offset == 0.0 for p in ports):
            return raw
        maps = [(i, p.scale, p.offset) for i, p in enumerate(ports) if p.scale != 1.0 or p.offset != 0.0]

        def read():
            values = raw()
            for i, scale, offset in maps:
                values[i] = scale * values[i] + offset
            return values
        return read

    def writer(self, names):
        ports = [self._port(n) for n in names]
        raw = self._fmu.writer([p.name for p in ports])
        if all(p.scale == 1.0 and p.offset == 0.0 for p in ports):
            return raw
        maps = [(i, p.scale, p.offset) for i, p in enumerate(ports) if p.scale != 1.0 or p.offset != 0.0]

        def write(values):
            values = list(values)
            for i, scale, offset in maps:
                values[i] = (values[i] - offset) / scale
            raw(values)
        return write

    def set(self, name: str, value):
        p = self._port(name)
        if p.identity or isinstance(value, (str, bool)):
            return self._fmu.set(p.name, value)
        return self._fmu.set(p.name, (float(value) - p.offset) / p.scale)

    def get(self, name: str):
        p = self._port(name)
        value = self._fmu.get(p.name)
        return value if p.identity else p.scale * value + p.offset

    def real_reader(self, names):
        ports = [self._port(n) for n in names]
        raw = self._fmu.real_reader([p.name for p in ports])
        if all(p.scale == 1.0 and p.offset == 0.0 for p in ports):
            return raw
        scales, offsets = [p.scale for p in ports], [p.offset for p in ports]
        return lambda: [s * v + o for s, v, o in zip(scales, raw(), offsets)]

    def real_writer(self, names):
        ports = [self._port(n) for n in names]
        raw = self._fmu.real_writer([p.name for p in ports])
        if all(p.scale == 1.0 and p.offset == 0.0 for p in ports):
            return raw
        scales, offsets = [p.scale for p in ports], [p.offset for p in ports]
        return lambda values: raw([(v - o) / s for v, s, o in zip(values, scales, offsets)])
