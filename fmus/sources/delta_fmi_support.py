"""Helpers shared by the slave scripts (shipped inside each FMU).

Registration of vector and parameter variables with units in their
descriptions, the ModelStructure that pythonfmu leaves out (InitialUnknowns and
output dependencies), checks that turn bad input into a logged FMI error, and
:class:`BlockReals`, the fast path for fmi2GetReal / fmi2SetReal.
"""
from __future__ import annotations

import math
import sys
from dataclasses import fields

from pythonfmu import Fmi2Causality, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from components.parameters import ROBOT_PARAMETER_DOCS, RobotParameters



def tidy_sys_path() -> None:
    """Drop repeated entries of sys.path, keeping the first of each (which is what imports use).

    pythonfmu 0.7 appends the FMU's resources folder to sys.path on every instantiation: over
    100 instantiations in one process, 100 copies. Our slaves call this when they are made.
    """
    sys.path[:] = list(dict.fromkeys(sys.path))


class BlockReals:
    """Put first among a slave's bases: fmi2GetReal and fmi2SetReal of variables registered with
    :func:`register_vector` and :func:`register_output` go list by list instead of value by value.

    pythonfmu 0.7 looks up, type-checks and calls one getter (or setter) per value; the master
    reads and writes the same value references every step. For each list of value references
    met, a reader (writer) is built once: runs of consecutive elements of one vector become one
    slice, and an input vector's ``on_set`` is called once per call. Values and their order are
    exactly pythonfmu's; a reference outside these blocks goes the pythonfmu way (and its errors).
    The last list of references read (written) is compared first, before any look-up: a master
    repeats the same call every step.
    """

    def _table(self, name: str) -> dict:
        """The instance's table ``name``, made on first use (get_real and set_real run every step:
        no new dict per call)."""
        table = self.__dict__.get(name)
        if table is None:
            table = self.__dict__[name] = {}
        return table

    def _plan(self, vrs, writing: bool):
        """[(block source, first, stop, values list, on_set)] for ``vrs``, or None if any is not a block."""
        table, parts = self._table("_delta_blocks"), []
        for vr in vrs:
            block = table.get(vr)
            if block is None or (writing and block[2] is None):
                return None
            source, index, values, on_set = block
            if parts and parts[-1][0] is source and parts[-1][2] == index:
                parts[-1][2] = index + 1
            else:
                parts.append([source, index, index + 1, values, on_set])
        return parts

    def get_real(self, vrs):
        last = self.__dict__.get("_delta_last_read")
        if last is not None and last[0] == vrs:     # the master reads the same references every step
            return last[1]()
        key = tuple(vrs)
        cache = self._table("_delta_readers")
        reader = cache.get(key)
        if reader is None:
            parts = self._plan(key, writing=False)
            if parts is None:
                return super().get_real(vrs)
            parts = [(src, a, b) for src, a, b, _, _ in parts]
            if len(parts) == 1:
                (src, a, b), = parts

                def reader():
                    return list(src()[a:b])
            else:
                def reader():
                    out = []
                    for src, a, b in parts:
                        out += src()[a:b]
                    return out
            cache[key] = reader
        self.__dict__["_delta_last_read"] = (list(vrs), reader)
        return reader()

    def set_real(self, vrs, values):
        last = self.__dict__.get("_delta_last_write")
        if last is not None and last[0] == vrs:     # ... and writes the same references every step
            return last[1](values)
        key = tuple(vrs)
        cache = self._table("_delta_writers")
        writer = cache.get(key)
        if writer is None:
            parts = self._plan(key, writing=True)
            if parts is None:
                return super().set_real(vrs, values)
            slices, offset = [], 0
            for _, a, b, target, on_set in parts:
                slices.append((target, a, b, offset, offset + b - a))
                offset += b - a
            hooks = list(dict.fromkeys(on_set for *_, on_set in parts if on_set is not None))
            if len(slices) == 1 and not hooks:
                (target, a, b, i, j), = slices

                def writer(values):
                    target[a:b] = values[i:j]
            else:
                def writer(values):
                    for target, a, b, i, j in slices:
                        target[a:b] = values[i:j]
                    for hook in hooks:
                        hook()
            cache[key] = writer
        self.__dict__["_delta_last_write"] = (list(vrs), writer)
        writer(values)


def register_vector(slave, name: str, causality, what: str, unit: str, on_set=None, read=None,
                    tunable: bool = False) -> list:
    """Register ``name[1..3]`` backed by the list attribute ``slave.<name>`` (FMI structured names).

    ``on_set()`` is called after an input or parameter element is set; ``read()``,
    if given, returns the list to read outputs from (computed on demand). The elements
    form one block for :class:`BlockReals`. A parameter is ``fixed``, or ``tunable`` (FMI 2.0 section 2.2.7: a
    master may set it between steps, in slaveInitialized state) when ``tunable``.
    """
    values = getattr(slave, name)
    source = read or (lambda: values)
    writable = causality in (Fmi2Causality.input, Fmi2Causality.parameter)
    blocks = slave.__dict__.setdefault("_delta_blocks", {})
    for i in range(len(values)):
        kwargs = dict(causality=causality, description=f"{what} {i + 1}, {unit}",
                      getter=lambda i=i: source()[i])
        if causality in (Fmi2Causality.input, Fmi2Causality.parameter):
            def setter(v, i=i):
                values[i] = v
                if on_set is not None:
                    on_set()
            kwargs["setter"] = setter
        if causality == Fmi2Causality.parameter:
            kwargs["variability"] = Fmi2Variability.tunable if tunable else Fmi2Variability.fixed
        elif causality == Fmi2Causality.output:
            kwargs["initial"] = Fmi2Initial.calculated
        var = Real(f"{name}[{i + 1}]", **kwargs)
        slave.register_variable(var, nested=False)
        blocks[var.value_reference] = (source, i, values if writable else None, on_set)
    return values


def register_output(slave, name: str, what: str, unit: str) -> None:
    """A scalar Real output backed by ``slave.<name>``."""
    var = Real(name, causality=Fmi2Causality.output, initial=Fmi2Initial.calculated, description=f"{what}, {unit}")
    slave.register_variable(var)
    blocks = slave.__dict__.setdefault("_delta_blocks", {})
    blocks[var.value_reference] = (lambda: (getattr(slave, name),), 0, None, None)


def register_parameter(slave, name: str, what: str, unit: str = "") -> None:
    """A fixed parameter backed by ``slave.<name>``; its type follows the attribute's."""
    value = getattr(slave, name)
    kind = String if isinstance(value, str) else Integer if isinstance(value, int) else Real
    description = f"{what}, {unit}" if unit else what
    slave.register_variable(kind(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                 description=description))


def register_robot_parameters(slave) -> None:
    """The robot parameters of Table 1 as FMU parameters with their defaults."""
    defaults = RobotParameters()
    for f in fields(RobotParameters):
        value = getattr(defaults, f.name)
        setattr(slave, f.name, value if isinstance(value, str) else float(value))
        what, unit = ROBOT_PARAMETER_DOCS[f.name]
        register_parameter(slave, f.name, what, unit)


def robot_parameters(slave) -> RobotParameters:
    values = {f.name: getattr(slave, f.name) for f in fields(RobotParameters)}
    return RobotParameters(**{k: v if isinstance(v, str) else float(v) for k, v in values.items()})


def finish_model_description(root, feedthrough: dict):
    """Add InitialUnknowns and output dependencies to pythonfmu's modelDescription element.

    ``feedthrough`` maps an output name to the input names it depends on directly
    (missing or empty: no direct dependence). InitialUnknowns lists the outputs and the
    calculated parameters, in index order (FMI 2.0, section 2.2.8).
    """
    variables = root.find("ModelVariables")
    index = {v.get("name"): str(i + 1) for i, v in enumerate(variables)}
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    unknowns = set()
    for unknown in list(outputs) if outputs is not None else []:
        name = variables[int(unknown.get("index")) - 1].get("name")
        deps = feedthrough.get(name, ())
        unknown.set("dependencies", " ".join(index[d] for d in deps))
        if deps:
            unknown.set("dependenciesKind", " ".join("fixed" for _ in deps))
        unknowns.add(int(unknown.get("index")))
    unknowns.update(i + 1 for i, v in enumerate(variables) if v.get("causality") == "calculatedParameter")
    if unknowns:
        initial = structure.makeelement("InitialUnknowns", {})
        for i in sorted(unknowns):
            initial.append(initial.makeelement("Unknown", {"index": str(i)}))
        structure.append(initial)
    return root


def check_finite(slave, names, values, time: float) -> bool:
    """Log an error naming the first non-finite input and return False (fmi2Discard).

    The sum of finite values minus itself is 0; only when it is not (a NaN, an infinity or
    an overflowing sum) are the values looked at one by one: this runs every step.
    """
    total = sum(values)
    if total - total == 0.0:
        return True
    for name, value in zip(names, values):
        if not math.isfinite(value):
            slave.log(f"{slave.modelName} '{slave.instance_name}': input {name} = {value!r} at t = {time:.6g} s "
                      f"is not finite", Fmi2Status.error)
            return False
    return True


def fail(slave, what: str, exc: Exception, time: float):
    """Raise a RuntimeError whose text says which FMU failed, what, why and when.

    pythonfmu reports an exception as fmi2Fatal with its repr in the log.
    """
    raise RuntimeError(f"{slave.modelName} '{slave.instance_name}' {what} at t = {time:.6g} s: {exc}") from exc
